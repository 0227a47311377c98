/* cache.h — private: bounded, thread-safe caches of what does not change between requests
 * (issue 10): the trajectory per (joint, wheel radius), the radiation model per its
 * configuration, the track fit per parameter set. See cache.c. */
#ifndef RI_API_CACHE_H
#define RI_API_CACHE_H

#include <stddef.h>

#include "api_internal.h"

typedef struct ri_api_shared ri_api_shared; /* one reference to a cached object */

/* The object a reference holds (borrowed: valid until ri_api_shared_release). */
const void *ri_api_shared_get(const ri_api_shared *s);
/* Drops the reference (NULL allowed); the object is freed with its last reference. */
void ri_api_shared_release(ri_api_shared **p);

/* The trajectory of joint j for wheel radius r, shared by every request with the same
 * geometry (profile joints are built per request, not cached). 0 and *out (a reference
 * the caller releases), or the ri_trajectory_new status with err filled. */
int ri_api_cached_trajectory(const ri_joint *j, double r, ri_api_shared **out, ri_error *err);

/* The radiation model of c (same contract as ri_api_cached_trajectory). */
int ri_api_cached_radiation(const ri_radiation_config *c, ri_api_shared **out, ri_error *err);

/* The track fit computed by fit(p, origin, fit_in): coefficients, report and status are
 * looked up by (p, origin, *fit_in) and copied to the outputs; fit runs on a miss only. */
typedef int (*ri_api_fit_fn)(ri_fit_origin origin, const ri_track_params *p, ri_rational *fit,
                             ri_fit_report *rep, ri_error *err);
int ri_api_cached_fit(ri_api_fit_fn fit, ri_fit_origin origin, const ri_track_params *p,
                      ri_rational *coef, ri_fit_report *rep, ri_error *err);

#endif
