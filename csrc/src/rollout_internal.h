/*
 * Bookkeeping shared by the rollout kernels (rollout.c: the exact lane kernel and the
 * scalar loop; rollout_fast.c: the fast lane kernel): argument checks, the output sink,
 * samples, and the start and end of a member. None of it is on the arithmetic path.
 */
#ifndef TWR_ROLLOUT_INTERNAL_H
#define TWR_ROLLOUT_INTERNAL_H

#include "twr_internal.h"

/* Multi-versioned kernels where the compiler and platform support it (x86-64 with GCC
 * and ifunc): the best of AVX-512, AVX2 and baseline SSE2 is picked at load time. */
#if defined(TWR_TARGET_CLONES) && defined(__x86_64__) && defined(__GNUC__)
#define TWR_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define TWR_CLONES
#endif

/* Lane helpers must be inlined into each clone of a step to get its instruction set (a
 * callee is not cloned with its caller). */
#if defined(__GNUC__)
#define TWR_LANE_INLINE static inline __attribute__((always_inline))
#else
#define TWR_LANE_INLINE static inline
#endif

/** Where a rollout writes, and the settings the bookkeeping needs. */
typedef struct twr__sink {
    twr_rollout_output *out;
    long n_rec, rec, hold, n_steps;
    twr_real limit, fall, dt, ref;
    /* what the metrics observe besides the state: the plant's contact forces and the law's
       V (twr__make_sink sets them) */
    const twr_params *plant;
    const twr_controller *ctrl;
    int reaction;
} twr__sink;

/** One signal's trapezoid: the sum, the previous time and value (has: a previous point). */
typedef struct twr__trap {
    twr_real sum, t, f;
    int has;
} twr__trap;

/** One signal's online 2 % settling time (the rule of twr.sim.stepmetrics). */
typedef struct twr__settle {
    twr_real first, peak, when;
    int has;
} twr__settle;

/** The metrics of one member accumulated at every step (twr_rollout_output.metrics). */
typedef struct twr__acc {
    twr__trap ise_pitch, ise_speed, energy;
    twr__settle pitch, speed;
    twr_real peak_pitch, peak_speed, peak_err, peak_torque, past, sign, span;
    /* the extras of twr.sim.stepmetrics.StepAccumulator (NaN: nothing seen yet) */
    twr_real v_start, v_prev, v_max, v_rise; /* the law's V: first, last, largest, rise */
    twr_real demand, normal_min, liftoff;    /* contact: max |F_t|/F_n, min F_n, lift-off s */
    twr_real torque_prev, variation;         /* the torque's total variation */
    twr_real speed_abs;                      /* settling time in the absolute speed band */
    twr_real stiff;                          /* RK4 steps with rho dt > TWR_STIFF_LIMIT */
    long last; /* the step last counted in the whole run (a chunk's start repeats it) */
    int has_state;
    long base; /* steps run before this call (a member continued from metrics_carry) */
} twr__acc;

/** A member's metrics before its first state (nothing counted). */
void twr__acc_init(twr__acc *a);

/** Count member state x at step k (and the torque applied from it when with_torque); does
 *  nothing when the output has no metrics array or a is NULL. */
void twr__acc_add(const twr__sink *s, twr__acc *a, long k, const twr_real x[4], twr_real torque,
                  int with_torque);

/** twr__acc_add() given sn, cs = sin and cos of x's pitch (twr__sincos: the same bits). */
void twr__acc_add_sc(const twr__sink *s, twr__acc *a, long k, const twr_real x[4],
                     twr_real torque, int with_torque, twr_real sn, twr_real cs);

/** Whether one RK4 step from x with the stage slopes d1, d2, d3 is stiff (the rule of
 *  twr.sim.numerics.stiff_steps): |d3 - d2| dt > TWR_STIFF_LIMIT dt/2 |d2 - d1| above the
 *  rounding of the state, or a non-finite stage. */
static inline int twr__stiff_rule(twr_real num, twr_real den, twr_real xx, twr_real dd,
                                  twr_real dt);
static inline int twr__stiff_step(const twr_real x[4], const twr_real d1[4],
                                  const twr_real d2[4], const twr_real d3[4], twr_real dt) {
    twr_real num = 0, den = 0, xx = 0, dd = 0;
    int q;
    for (q = 0; q < 4; q++) {
        twr_real u = d3[q] - d2[q], v = d2[q] - d1[q];
        num += u * u;
        den += v * v;
        xx += x[q] * x[q];
        dd += d1[q] * d1[q];
    }
    return twr__stiff_rule(num, den, xx, dd, dt);
}

/** The rule of twr__stiff_step() from the sums of squares of d3 - d2, d2 - d1, x and d1 (in
 *  that component order: a lane kernel sums them over its lanes the same way). */
static inline int twr__stiff_rule(twr_real num, twr_real den, twr_real xx, twr_real dd,
                                  twr_real dt) {
    twr_real scale, floor_;
    num = TWR_SQRT(num);
    den = TWR_R(0.5) * dt * TWR_SQRT(den);
    /* a difference of stages at the rounding of the state says nothing */
    scale = TWR_SQRT(xx) + dt * TWR_SQRT(dd);
    floor_ = TWR_R(1e3) * TWR_EPSILON * scale;
    /* without branches, so that a lane kernel's loop over its lanes vectorises */
    return ((num * dt > (twr_real)TWR_STIFF_LIMIT * den) & (den > floor_)) | !twr__finite(num);
}

/** Count one step of member a as stiff or not (nothing when a is NULL or no metrics). */
static inline void twr__acc_stiff(const twr__sink *s, twr__acc *a, int stiff) {
    if (a != NULL && s->out->metrics != NULL) a->stiff += (twr_real)stiff;
}

/** The end status of a member whose state after a step is `end` (FELL or NONFINITE):
 *  NUMERICAL when its accumulated stiff steps reached TWR_STIFF_STEPS (with metrics only). */
static inline twr_sim_status twr__end_status(const twr__sink *s, const twr__acc *a,
                                             twr_sim_status end) {
    if (a == NULL || s->out->metrics == NULL) return end;
    return a->stiff >= (twr_real)TWR_STIFF_STEPS ? TWR_SIM_NUMERICAL : end;
}

/** TWR_OK or the error code of a rollout's arguments. */
int twr__rollout_check(const twr_params *plant, const twr_controller *ctrl,
                       const twr_rollout_config *cfg, const twr_real *x0, size_t n,
                       twr_rollout_output *out);

/** The sink of a checked configuration, its metrics observing the plant and the law. */
twr__sink twr__make_sink(const twr_rollout_config *cfg, twr_rollout_output *out,
                         const twr_params *plant, const twr_controller *ctrl);

/** Fill member i's samples with NaN (saturated 0) before it runs. */
void twr__member_begin(const twr__sink *s, size_t i);

/** Member i's samples filled with NaN and its metrics started (a kernel that starts its
 *  members itself, as twr_rollout_sensed() does). */
void twr__member_open(const twr__sink *s, size_t i, twr__acc *a);

/** Sample member i at step k if k is a sample step: the state, and the torque and
 *  saturation flag when with_torque. */
void twr__record(const twr__sink *s, size_t i, long k, const twr_real x[4], twr_real torque,
                 twr_real sat, int with_torque);

/** End member i with a ::twr_sim_status at end_step in state x, writing its metrics from
 *  a (a NaN row when a is NULL: a kernel that does not accumulate). */
void twr__member_end(const twr__sink *s, size_t i, twr_sim_status status, long end_step,
                     const twr_real x[4], const twr__acc *a);

/** A lane's member i after its step k (state x; bad: a stage failed, term: its terminal
 *  status, cs: the control status of the law now applied, torque and sat its output): end
 *  the member or record a due sample (resetting *rec_left). Returns 1 when the member
 *  ended (the lane is free), 0 when it runs on. */
int twr__lane_after_step(const twr__sink *s, size_t i, long k, const twr_real x[4],
                         twr_real bad, twr_real term, twr_real cs, twr_real torque,
                         twr_real sat, long *rec_left, const twr__acc *a);

/** Status of x after a step: NONFINITE over FELL over still running (COMPLETED = 0). */
twr_sim_status twr__terminal(const twr_real x[4], twr_real fall);

/** The rollout status of a control status other than OK (as twr_real in the lanes). */
twr_sim_status twr__sim_code(twr_real ctrl_status);

/** Step 0 of member i with the exact law: returns 1 if it is still running (its torque and
 *  flag in the outputs), 0 if it ended at step 0. */
int twr__member_start(const twr__sink *s, const twr_controller *c, twr_real speed_ref,
                      size_t i, const twr_real x[4], twr_real *torque, twr_real *sat,
                      twr__acc *a);

/** The exact law at one state, saturated: torque, flag and control status (as twr_real). */
twr_real twr__control_point(const twr_controller *c, const twr_real x[4], twr_real speed_ref,
                            twr_real limit, twr_real *sat, twr_real *status);

#endif /* TWR_ROLLOUT_INTERNAL_H */
