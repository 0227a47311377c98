/* consumer.c — a program of a user of the installed librailimpact, built by
 * tests/install/run.sh once with `pkg-config --cflags --libs railimpact` and once with
 * find_package(railimpact) (consumer/CMakeLists.txt). Checks two laws through the installed
 * headers and library: the A-weighting is 0 dB at 1 kHz (IEC 61672-1), and two equal levels
 * sum to 10 lg 2 = 3.0103 dB more. Exit status 0 when both hold. */
#include <stdio.h>

#include <railimpact/spectrum.h>

static double dist(double a, double b)
{
    return a > b ? a - b : b - a;
}

int main(void)
{
    const double L[2] = {80.0, 80.0};
    double a = ri_a_weighting(1000.0);
    double s = ri_level_sum(L, 2);
    printf("consumer: A(1 kHz) = %.4f dB, 80 dB (+) 80 dB = %.4f dB\n", a, s);
    if (dist(a, 0.0) > 0.01 || dist(s, 83.0102999566) > 1e-6) {
        fprintf(stderr, "consumer: wrong values from the installed librailimpact\n");
        return 1;
    }
    return 0;
}
