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

/* 1000 cases (the most a job may hold) with loss of contact (120-215 km/h x 50 loads) at a
 * 1e-10 tolerance: ~15 ms each under ASan with the fourth-order step, ~15 s of work for one
 * worker however idle the machine (walking pace is no help: without loss of contact 1e-10 costs
 * little). For tests that need a job still running when they act on it (cancel, drain,
 * waiters); the computation is cancellable inside a case, so stopping it stays prompt. */
#define HT_SLOW                                                                                \
    "{" HT_JOINT                                                                               \
    ",\"vehicle\":{\"speeds_kmh\":[120,125,130,135,140,145,150,155,160,165,170,175,180,185,"   \
    "190,195,200,205,210,215]},\"sweep\":{\"static_load_kn\":[50,52,54,56,58,60,62,64,66,68,"  \
    "70,72,74,76,78,80,82,84,86,88,90,92,94,96,98,100,102,104,106,108,110,112,114,116,118,"    \
    "120,122,124,126,128,130,132,134,136,138,140,142,144,146,148]},\"solver\":{\"rtol\":1e-"   \
    "10},\"output\":{\"history\":false}}"

#endif
