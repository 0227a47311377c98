/* railimpact/status.h — status codes and the optional error out-parameter.
 *
 * Every library call returns an int in three bands (as SUNDIALS does):
 *   0  success, >0 informational (the result is usable), <0 error (no result).
 * The codes and their texts come from one X-macro table, so they cannot drift.
 * Functions that can fail take an optional `ri_error *err` (NULL allowed) that
 * receives the code and a message naming the offending quantity. */
#ifndef RAILIMPACT_STATUS_H
#define RAILIMPACT_STATUS_H

#ifdef __cplusplus
extern "C" {
#endif

/* X(symbol, value, text) */
#define RI_STATUS_LIST(X)                                                                      \
    X(RI_OK, 0, "success")                                                                     \
    X(RI_WINDOW_EXTENDED, 1,                                                                   \
      "the event is longer than the analysis window; window lengthened")                       \
    X(RI_NOT_SETTLED, 2, "the force had not settled when the duration budget ran out")         \
    X(RI_ERR_NULL, -1, "a required argument is NULL")                                          \
    X(RI_ERR_INPUT, -2, "an input value is out of its valid range")                            \
    X(RI_ERR_NOMEM, -3, "out of memory")                                                       \
    X(RI_ERR_STEP_BUDGET, -4, "the integrator exhausted its step budget")                      \
    X(RI_ERR_FIT, -5, "the rational fit of the track receptance failed")                       \
    X(RI_ERR_NUMERIC, -6, "a computation produced a non-finite value")                         \
    X(RI_ERR_UNSTABLE, -7, "the track model has a pole in the right half-plane")               \
    X(RI_ERR_CANCELLED, -8, "the computation was cancelled by the caller")                     \
    X(RI_ERR_LINALG, -9, "a linear-algebra routine failed")

enum ri_status {
#define RI_STATUS_ENUM(sym, val, text) sym = (val),
    RI_STATUS_LIST(RI_STATUS_ENUM)
#undef RI_STATUS_ENUM
};

#define RI_ERROR_MSG_LEN 256

/* Filled by failing calls when non-NULL. Owned by the caller (usually on its stack). */
typedef struct ri_error {
    int code;
    char msg[RI_ERROR_MSG_LEN];
} ri_error;

/* Symbolic name ("RI_ERR_INPUT") and text of a code; static strings, never NULL. */
const char *ri_status_name(int code);
const char *ri_status_text(int code);

/* Sets err (if non-NULL) to code and a printf-style message; returns code. */
int ri_error_set(ri_error *err, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

#ifdef __cplusplus
}
#endif
#endif
