/* http_requests.h — request bodies shared by the HTTP tests (the Fig. 7 joint). */
#ifndef RI_HTTP_REQUESTS_H
#define RI_HTTP_REQUESTS_H

#define HT_JOINT                                                                               \
    "\"joint\":{\"type\":\"dipped\",\"gap_mm\":7,\"height_difference_mm\":1,"                  \
    "\"dip_depth_mm\":10,\"dip_length_m\":0.5}"

/* Fig. 7 at 80 km/h, no history. */
#define HT_FIG7 "{" HT_JOINT ",\"vehicle\":{\"speed_kmh\":80},\"output\":{\"history\":false}}"

/* Three speeds with history. */
#define HT_SWEEP3                                                                              \
    "{" HT_JOINT ",\"vehicle\":{\"speeds_kmh\":[60,120,160]},\"output\":{\"history\":true}}"

/* 19 speeds x 10 loads = 190 cases: long enough to be caught queued or running. */
#define HT_BIG                                                                                 \
    "{" HT_JOINT ",\"vehicle\":{\"speeds_kmh\":[40,50,60,70,80,90,100,110,120,130,140,150,"    \
    "160,170,180,190,200,210,220]},\"sweep\":{\"static_load_kn\":[50,60,70,80,90,100,110,"     \
    "120,130,140]},\"output\":{\"history\":false}}"

/* 100 cases with loss of contact (120-210 km/h x 10 loads) at a 1e-10 tolerance: ~30 ms each
 * in a Release build, ~3 s of work per worker however idle the machine (walking pace is no
 * help: without loss of contact 1e-10 costs little). For tests that need a job still running
 * when they act on it (cancel, drain); the computation is cancellable inside a case, so
 * stopping it stays prompt. */
#define HT_SLOW                                                                                \
    "{" HT_JOINT ",\"vehicle\":{\"speeds_kmh\":[120,130,140,150,160,170,180,190,200,210]},"    \
    "\"sweep\":{\"static_load_kn\":[50,60,70,80,90,100,110,120,130,140]},"                     \
    "\"solver\":{\"rtol\":1e-10},\"output\":{\"history\":false}}"

#endif
