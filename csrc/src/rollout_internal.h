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
    int has_state;
    long base; /* steps run before this call (a member continued from metrics_carry) */
} twr__acc;

/** Count member state x at step k (and the torque applied from it when with_torque); does
 *  nothing when the output has no metrics array or a is NULL. */
void twr__acc_add(const twr__sink *s, twr__acc *a, long k, const twr_real x[4], twr_real torque,
                  int with_torque);

/** TWR_OK or the error code of a rollout's arguments. */
int twr__rollout_check(const twr_params *plant, const twr_controller *ctrl,
                       const twr_rollout_config *cfg, const twr_real *x0, size_t n,
                       twr_rollout_output *out);

/** The sink of a checked configuration. */
twr__sink twr__make_sink(const twr_rollout_config *cfg, twr_rollout_output *out);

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
