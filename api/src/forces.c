/* forces.c — the track engineer's quantities of one case: P1 and P2 forces, the Jenkins
 * et al. (1974) P2 beside them, and the dip angle of the geometry (issue 11).
 *
 * Design: reads the case's simulated record (borrowed) and the request; everything is
 * computed by the core (railimpact/forces.h, ri_joint_dip_angle) and only converted to user
 * units here. Extraction and reasoning: docs/forces.md. */
#include <math.h>

#include "api_internal.h"
#include "railimpact/forces.h"

/* "jenkins": the equivalent track of the eq. (5) receptance in use for this wheel. */
static json_t *jenkins_json(const ri_jenkins_track *t, double f_c, ri_jb *b)
{
    json_t *o = ri_jb_object(b);
    ri_jb_num(b, o, "track_mass_kg", t->M_t);
    ri_jb_num(b, o, "track_stiffness_n_per_m", t->K_t);
    ri_jb_num(b, o, "track_damping_ns_per_m", t->C_t);
    ri_jb_num(b, o, "p2_frequency_hz", t->f_2);
    ri_jb_num(b, o, "p2_lowpass_hz", f_c);
    return o;
}

void ri_api_forces_json(const ri_request *rq, size_t g, const ri_sim_config *cfg,
                        const ri_sim_result *res, json_t *o, ri_jb *b)
{
    if (b->failed) {
        return;
    }
    const double two_alpha = ri_joint_dip_angle(&rq->geoms[g].joint);
    ri_jenkins_track t;
    if (ri_jenkins_track_of(&cfg->track, cfg->wheel.M, &t, NULL) != RI_OK) {
        ri_jb_fail(b, 2, "jenkins");
        return;
    }
    const double f_c = RI_P2_CUTOFF_FACTOR * t.f_2;
    ri_p1p2 p;
    /* P1: the located peak if it comes first (more exact than the samples) */
    const int rc = ri_p1p2_extract_peak(res->f, res->n, res->t0, res->dt, cfg->W, f_c,
                                        res->peak_t, res->peak_f, &p, NULL);
    if (rc != RI_OK) {
        ri_jb_fail(b, rc == RI_ERR_NOMEM ? 1 : 2, "p2_force_kn");
        return;
    }
    const ri_jenkins_input in = {
        .P0 = cfg->W, .two_alpha = two_alpha, .V = cfg->V, .M_u = cfg->wheel.M, .track = t};
    ri_jb_num(b, o, "dip_angle_mrad", two_alpha * 1e3);
    ri_jb_num(b, o, "p1_force_kn", p.P1 * 1e-3);
    ri_jb_num(b, o, "p1_time_s", p.t1);
    ri_jb_num(b, o, "p2_force_kn", p.P2 * 1e-3);
    ri_jb_num(b, o, "p2_time_s", p.t2);
    ri_jb_num(b, o, "p2_jenkins_kn", ri_p2_jenkins(&in) * 1e-3);
    ri_jb_set(b, o, "jenkins", jenkins_json(&t, f_c, b));
}
