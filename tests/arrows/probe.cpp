// A source of one layer that includes a header of a layer it must not see (tests/arrows/
// CMakeLists.txt): it must fail to compile, with the forbidden header "not found". The allowed
// header first shows that the layer's own tree is seen.
#include LPESIM_ARROW_ALLOWED
#include LPESIM_ARROW_FORBIDDEN

int main() { return 0; }
