/*
 * WebAssembly glue of the page: libtwr (csrc/src, compiled unchanged) plus a few entry points
 * that keep one simulated robot per slot and advance it with the library's own rollout.
 *
 * The page advances a robot in chunks of chunk_steps RK4 steps (a multiple of the control
 * period, so that every chunk starts at a control instant): one twr_rollout() call of
 * n_chunks * chunk_steps steps with record_every = chunk_steps, from the robot's current state.
 * A rollout has no hidden state besides x, so consecutive calls equal one long rollout, and
 * the page's samples are the samples of twr.simulate with the same settings.
 *
 * Numbers cross the boundary through static arrays whose addresses the page reads once
 * (web_io, web_states, web_torques, web_saturated): no allocation, no libc I/O.
 */
#include "twr/twr.h"

/** Robots the page can show side by side. */
#define WEB_SLOTS 2
/** Samples one web_advance() call can return (n_chunks + 1). */
#define WEB_MAX_RECORDS 4096
/** Size of the argument array web_io(). */
#define WEB_IO_SIZE 32

typedef struct web_robot {
    twr_params plant;
    twr_controller ctrl;
    twr_rollout_config cfg;
    twr_real state[4];
    int ready;
} web_robot;

static web_robot robots[WEB_SLOTS];
static twr_real io[WEB_IO_SIZE];
static twr_real rec_states[WEB_MAX_RECORDS * 4];
static twr_real rec_torques[WEB_MAX_RECORDS];
static unsigned char rec_saturated[WEB_MAX_RECORDS];
static long last_end_step;

/** Argument array (WEB_IO_SIZE reals) for web_setup() and web_set_state(). */
twr_real *web_io(void) { return io; }
/** Sample arrays of the last web_advance(): [n_rec][4] states, [n_rec] torques (N m) and
 *  [n_rec] saturation flags. */
twr_real *web_states(void) { return rec_states; }
twr_real *web_torques(void) { return rec_torques; }
unsigned char *web_saturated(void) { return rec_saturated; }
/** Capacity of the sample arrays. */
long web_max_records(void) { return WEB_MAX_RECORDS; }
/** Step (within the last web_advance() call) at which the robot's run ended. */
long web_end_step(void) { return last_end_step; }
/** 64 for this double build (twr_precision_bits()). */
int web_precision_bits(void) { return twr_precision_bits(); }

static web_robot *slot(int i) { return (i >= 0 && i < WEB_SLOTS) ? &robots[i] : 0; }

/*
 * Set up slot i from io[]: 0-6 M, m, I, Ip, l, r, g (SI); 7 kind (0 LFB, 1 LQR); 8-11 k1, kd,
 * kv, kw; 12 singular guard; 13-15 K (N m per m/s, rad, rad/s); 16 dt (s); 17 torque limit
 * (N m, 0 none); 18 hold steps (0 continuous); 19 fall angle (rad); 20 speed reference (m/s);
 * 21 LFB variant (a twr_lfb_variant, 0 corrected); 22 LQR on the position too (0: K is 13-15 on
 * xdot - xdot_ref, theta, thetadot; 1: K is 23-26 on x, xdot, theta, thetadot).
 * The state is set to zero. Returns TWR_OK or the library's negative error code.
 */
int web_setup(int i) {
    web_robot *w = slot(i), tmp;
    int err;
    if (!w) return TWR_ERR_NULL;
    err = twr_params_init(&tmp.plant, io[0], io[1], io[2], io[3], io[4], io[5], io[6]);
    if (err) return err;
    if (io[7] == 0) {
        twr_lfb lfb;
        twr_lfb_gains g;
        g.k1 = io[8];
        g.kd = io[9];
        g.kv = io[10];
        g.kw = io[11];
        err = twr_lfb_init(&lfb, &tmp.plant, &g, (int)io[21], io[12]);
        if (!err) err = twr_controller_lfb(&tmp.ctrl, &lfb);
    } else {
        twr_lqr lqr;
        int position = io[22] != 0;
        err = twr_lqr_init(&lqr, position ? &io[23] : &io[13], position);
        if (!err) err = twr_controller_lqr(&tmp.ctrl, &lqr);
    }
    if (err) return err;
    tmp.cfg.dt = io[16];
    tmp.cfg.torque_limit = io[17];
    tmp.cfg.hold_steps = (long)io[18];
    tmp.cfg.fall_angle = io[19];
    tmp.cfg.speed_ref = io[20];
    tmp.cfg.n_steps = 1;
    tmp.cfg.record_every = 1;
    tmp.state[0] = tmp.state[1] = tmp.state[2] = tmp.state[3] = 0;
    tmp.ready = 1;
    *w = tmp;
    return TWR_OK;
}

/** Set slot i's state from io[0..3] (m, m/s, rad, rad/s). */
int web_set_state(int i) {
    web_robot *w = slot(i);
    int q;
    if (!w || !w->ready) return TWR_ERR_NULL;
    for (q = 0; q < 4; q++) w->state[q] = io[q];
    return TWR_OK;
}

/** Copy slot i's state to io[0..3]. */
int web_get_state(int i) {
    web_robot *w = slot(i);
    int q;
    if (!w || !w->ready) return TWR_ERR_NULL;
    for (q = 0; q < 4; q++) io[q] = w->state[q];
    return TWR_OK;
}

/** Change slot i's speed reference (m/s) from the next chunk on. */
int web_set_speed_ref(int i, twr_real speed_ref) {
    web_robot *w = slot(i);
    if (!w || !w->ready) return TWR_ERR_NULL;
    w->cfg.speed_ref = speed_ref;
    return TWR_OK;
}

/*
 * Advance slot i by n_chunks chunks of chunk_steps RK4 steps: the samples (n_chunks + 1, the
 * first at the current state) go to the sample arrays and the state moves to the rollout's
 * final state. Returns the rollout's twr_sim_status (0 while running), or a negative error
 * code; web_end_step() then tells the step of the end.
 */
int web_advance(int i, long n_chunks, long chunk_steps) {
    web_robot *w = slot(i);
    twr_rollout_output out;
    int status = 0, err, q;
    long end_step = 0;
    twr_real final_state[4];
    if (!w || !w->ready) return TWR_ERR_NULL;
    if (n_chunks < 1 || chunk_steps < 1 || n_chunks + 1 > WEB_MAX_RECORDS) return TWR_ERR_CONFIG;
    w->cfg.n_steps = n_chunks * chunk_steps;
    w->cfg.record_every = chunk_steps;
    out.states = rec_states;
    out.torques = rec_torques;
    out.saturated = rec_saturated;
    out.status = &status;
    out.end_step = &end_step;
    out.final_state = final_state;
    err = twr_rollout(&w->plant, &w->ctrl, &w->cfg, 1, w->state, &out);
    if (err) return err;
    for (q = 0; q < 4; q++) w->state[q] = final_state[q];
    last_end_step = end_step;
    return status;
}

/** Is slot i's state in Omega_1 (LFB only; 0 for LQR)? (twr_lfb_in_region) */
int web_in_region(int i) {
    web_robot *w = slot(i);
    if (!w || !w->ready || w->ctrl.kind != TWR_CONTROLLER_LFB) return 0;
    return twr_lfb_in_region(&w->ctrl.lfb, w->state, w->cfg.speed_ref);
}

/** V1 at slot i's state (LFB only; 0 for LQR). (twr_lfb_v1) */
twr_real web_v1(int i) {
    web_robot *w = slot(i);
    if (!w || !w->ready || w->ctrl.kind != TWR_CONTROLLER_LFB) return 0;
    return twr_lfb_v1(&w->ctrl.lfb, w->state, w->cfg.speed_ref);
}

/*
 * The library's functions at slot i's state, for the tests on the shared vectors
 * (tests/vectors): the same calls as csrc/tests/test_libtwr.c makes.
 */

/** Slot i's law at its state and speed reference (twr_control): returns the twr_ctrl_status
 *  and writes the torque (N m) to io[0]. */
int web_control(int i) {
    web_robot *w = slot(i);
    if (!w || !w->ready) return TWR_ERR_NULL;
    return twr_control(&w->ctrl, w->state, w->cfg.speed_ref, &io[0]);
}

/** v of eq. 16 at slot i's state (twr_lfb_v, no guard; LFB only, 0 for LQR). */
twr_real web_lfb_v(int i) {
    web_robot *w = slot(i);
    twr_real n[4];
    if (!w || !w->ready || w->ctrl.kind != TWR_CONTROLLER_LFB) return 0;
    twr_to_normalised_state(&w->ctrl.lfb.params, w->state, n);
    return twr_lfb_v(&w->ctrl.lfb, n, w->cfg.speed_ref / w->ctrl.lfb.params.speed_scale);
}

/** Time derivative of slot i's state under a torque (N m), to io[0..3] (twr_dynamics). */
int web_dynamics(int i, twr_real torque) {
    web_robot *w = slot(i);
    if (!w || !w->ready) return TWR_ERR_NULL;
    twr_dynamics(&w->plant, w->state, torque, io);
    return TWR_OK;
}

/** Slot i's state after one RK4 step of dt (s) with the torque (N m) held, to io[0..3]
 *  (twr_rk4_step); the slot's state is unchanged. */
int web_rk4_step(int i, twr_real torque, twr_real dt) {
    web_robot *w = slot(i);
    if (!w || !w->ready) return TWR_ERR_NULL;
    twr_rk4_step(&w->plant, w->state, torque, dt, io);
    return TWR_OK;
}
