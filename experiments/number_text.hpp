#pragma once
// A double as history.csv writes it: "%.9g" in the C locale, the characters of
// std::to_chars(first, last, v, std::chars_format::general, 9), several times faster.
//
// Why: that std::to_chars computes the nine digits exactly by multi-word arithmetic, about 600
// instructions a number, and a start-up's history at 1 ms outputs has 205 000 of them: 129M of
// the 845M instructions of `lpesim run` at its defaults then. write_g9 took 38.7M, and since its
// digits go two at a time and are copied by fixed-size moves, 27.8M (write_csv, its caller:
// 52.7M -> 32.6M, a row per append).
//
// How: the nine digits come from one correctly rounded double product (or quotient) by an exact
// power of ten. Its error (at most 2^-53 relative, under 1.2e-7 on a nine-digit integer) cannot
// move the rounding unless the scaled value lies within 1e-6 of a tie or of 1e9. Those, and
// every number whose power of ten is not exact in a double (beyond 1e22), go to std::to_chars
// itself.
#include <string>

namespace lpesim::experiments {

// "%.6g": a number for labels, file names and messages, readable at any magnitude
// (std::to_string prints 1e-9 as 0.000000).
std::string short_number(double v);

// Writes v into [first, last) and returns the end of what it wrote; last - first must be at
// least 32 (what "%.9g" of any double needs, with room).
char* write_g9(char* first, char* last, double v);

}  // namespace lpesim::experiments
