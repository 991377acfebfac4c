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
#include "twr/twr_reaction.h"
#include "twr_web_io.h"

/** Robots the page can show side by side. */
#define WEB_SLOTS 2
/** Samples one web_advance() call can return (n_chunks + 1). */
#define WEB_MAX_RECORDS 4096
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
/** Length of the argument array (WEB_IO_SIZE of the generated layout). */
int web_io_size(void) { return WEB_IO_SIZE; }
/** The library's message of an error code (twr_error_message), a NUL-terminated string. */
const char *web_error_message(int code) { return twr_error_message(code); }

static web_robot *slot(int i) { return (i >= 0 && i < WEB_SLOTS) ? &robots[i] : 0; }

/*
 * Set up slot i from io[], laid out as twr_web_io.h says (generated from web/tools/web_abi.py):
 * the robot (SI), the plant (0 paper, 1 reaction), the controller (the LFB gains and guard of
 * the paper's law or of the reaction plant's, or an LQR gain), dt, torque limit, hold steps,
 * fall angle and speed reference. The state is set to zero. Returns TWR_OK or the library's
 * negative error code (TWR_ERR_CONFIG for an unknown plant or controller kind).
 */
int web_setup(int i) {
    web_robot *w = slot(i), tmp;
    twr_real kind = io[WEB_IO_KIND], plant = io[WEB_IO_PLANT];
    int err;
    if (!w) return TWR_ERR_NULL;
    if (plant != TWR_PLANT_PAPER && plant != TWR_PLANT_REACTION) return TWR_ERR_CONFIG;
    err = twr_params_init(&tmp.plant, io[WEB_IO_M], io[WEB_IO_m], io[WEB_IO_I], io[WEB_IO_Ip],
                          io[WEB_IO_l], io[WEB_IO_r], io[WEB_IO_g]);
    if (err) return err;
    if (kind == TWR_CONTROLLER_LFB || kind == TWR_CONTROLLER_LFB_REACTION) {
        twr_lfb_gains g;
        g.k1 = io[WEB_IO_K1];
        g.kd = io[WEB_IO_KD];
        g.kv = io[WEB_IO_KV];
        g.kw = io[WEB_IO_KW];
        if (kind == TWR_CONTROLLER_LFB) {
            twr_lfb lfb;
            err = twr_lfb_init(&lfb, &tmp.plant, &g, (int)io[WEB_IO_VARIANT], io[WEB_IO_GUARD]);
            if (!err) err = twr_controller_lfb(&tmp.ctrl, &lfb);
        } else {
            twr_lfb_reaction lfbr;
            err = twr_lfb_reaction_init(&lfbr, &tmp.plant, &g, io[WEB_IO_GUARD]);
            if (!err) err = twr_controller_lfb_reaction(&tmp.ctrl, &lfbr);
        }
    } else if (kind == TWR_CONTROLLER_LQR) {
        twr_lqr lqr;
        int position = io[WEB_IO_POSITION] != 0;
        err = twr_lqr_init(&lqr, position ? &io[WEB_IO_K4] : &io[WEB_IO_K3], position);
        if (!err) err = twr_controller_lqr(&tmp.ctrl, &lqr);
    } else {
        return TWR_ERR_CONFIG;
    }
    if (err) return err;
    /* every field of the rollout's settings is set: tmp is not zeroed */
    tmp.cfg.dt = io[WEB_IO_DT];
    tmp.cfg.torque_limit = io[WEB_IO_TORQUE_LIMIT];
    tmp.cfg.hold_steps = (long)io[WEB_IO_HOLD_STEPS];
    tmp.cfg.fall_angle = io[WEB_IO_FALL_ANGLE];
    tmp.cfg.speed_ref = io[WEB_IO_SPEED_REF];
    tmp.cfg.plant = plant == TWR_PLANT_REACTION ? TWR_PLANT_REACTION : TWR_PLANT_PAPER;
    tmp.cfg.n_steps = 1;
    tmp.cfg.record_every = 1;
    tmp.state[0] = tmp.state[1] = tmp.state[2] = tmp.state[3] = 0;
    tmp.ready = 1;
    *w = tmp;
    return TWR_OK;
}

/** Set slot i's state from io[WEB_IO_STATE..+3] (m, m/s, rad, rad/s). */
int web_set_state(int i) {
    web_robot *w = slot(i);
    int q;
    if (!w || !w->ready) return TWR_ERR_NULL;
    for (q = 0; q < 4; q++) w->state[q] = io[WEB_IO_STATE + q];
    return TWR_OK;
}

/** Copy slot i's state to io[WEB_IO_STATE..+3]. */
int web_get_state(int i) {
    web_robot *w = slot(i);
    int q;
    if (!w || !w->ready) return TWR_ERR_NULL;
    for (q = 0; q < 4; q++) io[WEB_IO_STATE + q] = w->state[q];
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
    out.metrics = NULL;
    out.metrics_carry = NULL;
    err = twr_rollout(&w->plant, &w->ctrl, &w->cfg, 1, w->state, &out);
    if (err) return err;
    for (q = 0; q < 4; q++) w->state[q] = final_state[q];
    last_end_step = end_step;
    return status;
}

/** Is slot i's state in Omega_1 of its LFB law (twr_lfb_in_region, or
 *  twr_lfb_reaction_in_region for the reaction plant's law)? 0 for LQR. */
int web_in_region(int i) {
    web_robot *w = slot(i);
    if (!w || !w->ready) return 0;
    if (w->ctrl.kind == TWR_CONTROLLER_LFB)
        return twr_lfb_in_region(&w->ctrl.lfb, w->state, w->cfg.speed_ref);
    if (w->ctrl.kind == TWR_CONTROLLER_LFB_REACTION)
        return twr_lfb_reaction_in_region(&w->ctrl.lfb_reaction, w->state, w->cfg.speed_ref);
    return 0;
}

/** V1 of slot i's LFB law at its state (twr_lfb_v1 or twr_lfb_reaction_v1); 0 for LQR. */
twr_real web_v1(int i) {
    web_robot *w = slot(i);
    if (!w || !w->ready) return 0;
    if (w->ctrl.kind == TWR_CONTROLLER_LFB)
        return twr_lfb_v1(&w->ctrl.lfb, w->state, w->cfg.speed_ref);
    if (w->ctrl.kind == TWR_CONTROLLER_LFB_REACTION)
        return twr_lfb_reaction_v1(&w->ctrl.lfb_reaction, w->state, w->cfg.speed_ref);
    return 0;
}

/*
 * The library's functions at slot i's state, for the tests on the shared vectors
 * (tests/vectors): the same calls as csrc/tests/test_libtwr.c makes.
 */

/** Slot i's law at its state and speed reference (twr_control): returns the twr_ctrl_status
 *  and writes the torque (N m) to io[WEB_IO_TORQUE]. */
int web_control(int i) {
    web_robot *w = slot(i);
    if (!w || !w->ready) return TWR_ERR_NULL;
    return twr_control(&w->ctrl, w->state, w->cfg.speed_ref, &io[WEB_IO_TORQUE]);
}

/** v of eq. 16 at slot i's state (twr_lfb_v, no guard; the paper's LFB only, 0 otherwise). */
twr_real web_lfb_v(int i) {
    web_robot *w = slot(i);
    twr_real n[4];
    if (!w || !w->ready || w->ctrl.kind != TWR_CONTROLLER_LFB) return 0;
    twr_to_normalised_state(&w->ctrl.lfb.params, w->state, n);
    return twr_lfb_v(&w->ctrl.lfb, n, w->cfg.speed_ref / w->ctrl.lfb.params.speed_scale);
}

/** Time derivative of slot i's state under a torque (N m) on the slot's plant, to
 *  io[WEB_IO_STATE..+3] (twr_dynamics or twr_reaction_dynamics). */
int web_dynamics(int i, twr_real torque) {
    web_robot *w = slot(i);
    if (!w || !w->ready) return TWR_ERR_NULL;
    if (w->cfg.plant == TWR_PLANT_REACTION)
        twr_reaction_dynamics(&w->plant, w->state, torque, &io[WEB_IO_STATE]);
    else
        twr_dynamics(&w->plant, w->state, torque, &io[WEB_IO_STATE]);
    return TWR_OK;
}

/** Slot i's state after one RK4 step of dt (s) with the torque (N m) held, on the slot's
 *  plant, to io[WEB_IO_STATE..] (twr_rk4_step or twr_reaction_rk4_step); the slot's state is
 *  unchanged. */
int web_rk4_step(int i, twr_real torque, twr_real dt) {
    web_robot *w = slot(i);
    if (!w || !w->ready) return TWR_ERR_NULL;
    if (w->cfg.plant == TWR_PLANT_REACTION)
        twr_reaction_rk4_step(&w->plant, w->state, torque, dt, &io[WEB_IO_STATE]);
    else
        twr_rk4_step(&w->plant, w->state, torque, dt, &io[WEB_IO_STATE]);
    return TWR_OK;
}
