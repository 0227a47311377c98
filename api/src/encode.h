/* encode.h — private: the number formatter of the response serialiser (encode.c). */
#ifndef RI_API_ENCODE_H
#define RI_API_ENCODE_H

#include <stddef.h>

/* x (finite) as jansson writes a real with JSON_REAL_PRECISION(10): printf's %.10g, then
 * ".0" appended to an integer-looking mantissa and the exponent without "+" or leading
 * zeros ("100.0", "0.0123", "1.5e-5", "1e20"). Writes a NUL-terminated string to out and
 * returns its length. */
size_t ri_api_format_real(double x, char out[32]);

#endif
