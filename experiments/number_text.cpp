#include "experiments/number_text.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

namespace lpesim::experiments {

namespace {

// 10^k, exact in a double for k <= 22.
constexpr double kPow10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                               1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

char* exact(char* first, char* last, double v) {
  return std::to_chars(first, last, v, std::chars_format::general, 9).ptr;
}

}  // namespace

char* write_g9(char* first, char* last, double v) {
  if (v == 0.0) {  // "0" and "-0", as "%.9g" writes them (a history has many)
    char* p = first;
    if (std::signbit(v)) *p++ = '-';
    *p++ = '0';
    return p;
  }
  uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  const int biased = static_cast<int>(bits >> 52 & 0x7ff);
  if (biased == 0 || biased == 0x7ff) return exact(first, last, v);  // subnormal, inf, NaN
  const double a = std::fabs(v);
  // X: the decimal exponent (10^X <= a < 10^(X+1)); from the binary one e2 (2^e2 <= a < 2^(e2+1))
  // it is floor(e2 log10 2) or one more, and (e2 78913) >> 18 is that floor or one off. The
  // range of y = a 10^(8 - X), the nine digits and what follows them, settles it.
  const int e2 = biased - 1023;
  int X = (e2 * 78913) >> 18;
  double y = 0;
  for (int tries = 0;; ++tries) {
    const int k = 8 - X;
    if (k > 22 || k < -22 || tries == 3) return exact(first, last, v);
    y = k >= 0 ? a * kPow10[k] : a / kPow10[-k];  // one rounding: the power is exact
    if (y < 1e8) --X;
    else if (y >= 1e9) ++X;
    else break;
  }
  // y is within 1.2e-7 of the exact product: near a tie, or near 1e9, let the exact conversion
  // decide. (Near 1e8 either side gives 100000000 at X: an exact product just below 1e8 has
  // the exponent X - 1 and rounds up to 1e9 there. Exact powers of ten, 1 or 0.01, land there.)
  if (1e9 - y < 1e-6) return exact(first, last, v);
  const uint64_t whole = static_cast<uint64_t>(y);  // y > 0: the floor
  const double frac = y - static_cast<double>(whole);
  if (std::fabs(frac - 0.5) < 1e-6) return exact(first, last, v);
  uint32_t digits = static_cast<uint32_t>(whole) + (frac > 0.5 ? 1 : 0);
  if (digits == 1000000000u) {  // rounded up to the next power of ten
    digits = 100000000u;
    ++X;
  }
  // The nine digits, two at a time, into d; d has room beyond them, so that the copies below
  // are of a fixed size (write_g9's buffer has room for them too: 32 characters, 16 at most
  // here), which the compiler makes a few moves instead of a call to memcpy per number.
  static constexpr char kPairs[] =
      "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
      "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
      "8081828384858687888990919293949596979899";
  char d[24] = {};
  d[0] = static_cast<char>('0' + digits / 100000000u);
  const uint32_t rest = digits % 100000000u, hi = rest / 10000u, lo = rest % 10000u;
  std::memcpy(d + 1, kPairs + 2 * (hi / 100u), 2);
  std::memcpy(d + 3, kPairs + 2 * (hi % 100u), 2);
  std::memcpy(d + 5, kPairs + 2 * (lo / 100u), 2);
  std::memcpy(d + 7, kPairs + 2 * (lo % 100u), 2);
  int nd = 9;  // "%g" drops trailing zeros, and the point with them
  while (nd > 1 && d[nd - 1] == '0') --nd;
  char* p = first;
  if (v < 0) *p++ = '-';
  if (X < -4 || X >= 9) {  // d.ddde+XX
    p[0] = d[0];
    p[1] = '.';
    std::memcpy(p + 2, d + 1, 8);
    p += nd > 1 ? nd + 1 : 1;
    p[0] = 'e';
    p[1] = X < 0 ? '-' : '+';
    const int e = X < 0 ? -X : X;  // at most 30 here (|8 - X| <= 22): two digits, as "%e" writes
    std::memcpy(p + 2, kPairs + 2 * e, 2);
    p += 4;
  } else if (X >= 0) {  // ddd.ddd
    std::memcpy(p, d, 9);
    if (nd > X + 1) {
      p[X + 1] = '.';
      std::memcpy(p + X + 2, d + X + 1, 8);
      p += nd + 1;
    } else {
      p += X + 1;
    }
  } else {  // 0.000ddd
    std::memcpy(p, "0.000", 5);
    std::memcpy(p + 1 - X, d, 9);  // after "0." and -X - 1 zeros
    p += 1 - X + nd;
  }
  (void)last;
  return p;
}

std::string short_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

}  // namespace lpesim::experiments
