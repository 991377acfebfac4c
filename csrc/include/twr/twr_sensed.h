/*
 * libtwr, the hardware in the sampled loop: what the controller sees (a noisy, delayed
 * state, or the instruments read through an estimator) and what drives the wheels (DC
 * motors behind a voltage driver). Twins of twr.hardware.sensing, twr.hardware.instruments, twr.hardware.estimators and
 * twr.hardware.motor, run by twr_rollout_sensed() with the semantics of the numpy engine's loop
 * (twr.sim.engines.numpy_rk4). Everything random is drawn by the caller (Python draws it exactly
 * as the numpy engine does, so the same seed gives the same numbers) and passed in; nothing
 * here allocates. Units, state layout and status codes are those of twr/twr.h.
 */
#ifndef TWR_SENSED_H
#define TWR_SENSED_H

#include "twr/twr.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Longest delay line (control periods) twr_rollout_sensed() keeps in its lanes. */
#define TWR_SENSED_MAX_LANE_DELAY 32

/* cffi-begin: the declarations below are read by tools/libtwr_cffi.py */

/** Which estimator turns the instruments' readings into the state the law sees. */
typedef enum twr_estimator_kind {
    TWR_ESTIMATOR_NONE = 0,          /**< the law sees the (noisy) state itself */
    TWR_ESTIMATOR_COMPLEMENTARY = 1, /**< ::twr_complementary_config */
    TWR_ESTIMATOR_KALMAN = 2         /**< ::twr_kalman_config */
} twr_estimator_kind;

/** The two DC gear motors and their driver (twr.hardware.motor.MotorModel's derived constants, for the
 *  whole robot: torques are totals of both wheels). */
typedef struct twr_motor {
    twr_real torque_per_amp;  /**< 2 eta N Kt, N m per A of winding current */
    twr_real emf_per_speed;   /**< Ke N, V per rad/s of relative wheel speed */
    twr_real resistance;      /**< winding resistance R, ohm, > 0 */
    twr_real current_limit;   /**< driver current limit, A, > 0 */
    twr_real supply_voltage;  /**< largest voltage the driver applies, V, > 0 */
    int inductive;            /**< 1: the current is a state advanced once per RK4 step */
    twr_real decay;           /**< exp(-dt R / L) over one RK4 step (inductive only) */
} twr_motor;

/* export-begin: twr export-c --estimator kalman copies from here to export-end into
 * twr_kalman.h (twr.firmware.kalman) */
/** One reading of the instruments (twr.hardware.instruments.Readings). */
typedef struct twr_readings {
    twr_real gyro;          /**< pitch rate + bias + noise, rad/s */
    twr_real accel_forward; /**< specific force along the body's forward axis, m/s^2 */
    twr_real accel_up;      /**< specific force along the body's up axis, m/s^2 */
    twr_real wheel_angle;   /**< wheel angle relative to the body, counted, rad */
} twr_readings;

/** The instruments' fixed settings (their random numbers come per sample, see
 *  twr_instruments_read()). */
typedef struct twr_instruments {
    twr_real accel_height;  /**< accelerometer height above the axle along the body, m */
    twr_real encoder_step;  /**< one encoder count, rad (0: the angle read exactly) */
} twr_instruments;

/** The complementary filter's constants (twr.hardware.estimators.ComplementaryFilter at a period). */
typedef struct twr_complementary_config {
    twr_real period;      /**< control period, s */
    twr_real radius;      /**< wheel radius, m */
    twr_real height;      /**< accelerometer height above the axle, m */
    twr_real blend;       /**< period / (time_constant + period), 1 */
    twr_real speed_blend; /**< period / (speed_time_constant + period), 1 */
    twr_real bias_gain;   /**< gain of the bias integral, 1/s^2 */
    int compensate;       /**< 1: the body's acceleration is taken out of the specific force */
} twr_complementary_config;

/** The steady-state Kalman filter designed by twr.hardware.estimators.kalman_design (state x, xdot,
 *  theta, thetadot, gyro bias; measurements gyro, forward specific force, wheel angle). */
typedef struct twr_kalman_config {
    twr_real A[5][5]; /**< discrete state matrix */
    twr_real B[5];    /**< discrete input column (input: torque N m, or the motor's voltage) */
    twr_real C[3][5]; /**< measurement matrix */
    twr_real D[3];    /**< measurement feed-through */
    twr_real K[5][3]; /**< gain: z = prior + K (y - C prior - D u) */
    twr_real radius;  /**< wheel radius, m (the first estimate's position) */
} twr_kalman_config;

/** An estimator's memory (either filter); fill with twr_estimator_reset(). */
typedef struct twr_estimator_state {
    int started;
    twr_real theta, bias, angle, speed, last_speed, last_rate; /* complementary */
    twr_real z[5];                                             /* Kalman */
} twr_estimator_state;

/* export-end */

/** What the sampled loop of twr_rollout_sensed() adds to a rollout. Arrays of random numbers
 *  are [n][n_samples][4], member-major; n_samples = n_steps / hold_steps + 1. */
typedef struct twr_sensed {
    long n_samples;           /**< samples per member of noise and draws */
    long delay_periods;       /**< transport delay of the law's output, control periods */
    twr_real *delay_line;     /**< workspace of 3 delay_periods reals (NULL when 0) */
    const twr_real *noise;    /**< NULL, or the noise added to the state the law sees */
    int estimator;            /**< a ::twr_estimator_kind; with one, draws is required */
    const twr_real *draws;    /**< per sample: the gyro's bias (with its walk), the gyro's
                                   noise, the accelerometer's forward and up noise */
    twr_instruments instruments;
    twr_complementary_config complementary;
    twr_kalman_config kalman;
    const twr_motor *motor;   /**< NULL: the law's torque is applied as is; else the held
                                   command is the driver's voltage */
} twr_sensed;

/** The driver's voltage for a total torque request at a relative wheel speed:
 *  R T / (2 eta N Kt) + Ke N w, clipped to the supply.
 *  @param m motor @param torque N m @param speed xdot / r - thetadot, rad/s
 *  @param at_supply output, 1 when the supply clipped it (may be NULL) @return V. */
twr_real twr_motor_voltage(const twr_motor *m, twr_real torque, twr_real speed, int *at_supply);

/** The total wheel torque of a winding current, clipped to the current limit.
 *  @param m motor @param current A @param limited output, 1 when clipped (may be NULL)
 *  @return N m. */
twr_real twr_motor_torque_of_current(const twr_motor *m, twr_real current, int *limited);

/** The settled winding current at a voltage and relative wheel speed, (V - Ke N w) / R, A. */
twr_real twr_motor_steady_current(const twr_motor *m, twr_real voltage, twr_real speed);

/** The instruments' reading of a true state with its accelerations (twr.hardware.instruments).
 *  @param ins settings @param p plant (r, g) @param state true state (SI)
 *  @param xddot m/s^2 @param thetaddot rad/s^2
 *  @param draw this sample's random numbers: bias, gyro noise, forward and up noise
 *  @param out output reading. */
void twr_instruments_read(const twr_instruments *ins, const twr_params *p,
                          const twr_real state[4], twr_real xddot, twr_real thetaddot,
                          const twr_real draw[4], twr_readings *out);

/** Start an estimator afresh (its first update initialises it from the reading). */
void twr_estimator_reset(twr_estimator_state *e);

/** One control period of the complementary filter: the state estimate from a reading.
 *  @param c constants @param e memory @param r reading @param state output (SI). */
void twr_complementary_update(const twr_complementary_config *c, twr_estimator_state *e,
                              const twr_readings *r, twr_real state[4]);

/** One control period of the Kalman filter: the state estimate from a reading and the input
 *  applied over the period that ends (torque N m, or the motors' voltage).
 *  @param k design @param e memory @param r reading @param u input @param state output. */
void twr_kalman_update(const twr_kalman_config *k, twr_estimator_state *e,
                       const twr_readings *r, twr_real u, twr_real state[4]);

/** The sampled (or, with a motor only, continuous) loop with the feedback path and motors of
 *  ``sensed``, with the semantics and operation order of twr.sim.engines.numpy_rk4.run: at
 *  each control instant the law sees the state plus its noise, or the estimate from the
 *  instruments read at the true state (its accelerations from the command applied over the
 *  period that ends); its output reaches the wheels delay_periods later (zero until then); a
 *  status other than OK in the output applied ends the member. Metrics are accumulated as
 *  twr_rollout() does (metrics_carry must be NULL: no chunks). Members run in lanes of a batch
 *  (structure of arrays, so the compiler vectorises the RK4 steps, the motors, the metrics and
 *  the Kalman filter across members), each with its own random numbers, estimator and delay
 *  line; the result equals twr_rollout_sensed_scalar() bit for bit. A delay longer than
 *  ::TWR_SENSED_MAX_LANE_DELAY periods runs that loop.
 *  @return as twr_rollout(), or ::TWR_ERR_CONFIG for inconsistent settings (noise or an
 *          estimator without hold_steps, a missing array or workspace). */
int twr_rollout_sensed(const twr_params *plant, const twr_controller *ctrl,
                       const twr_rollout_config *cfg, const twr_sensed *sensed, size_t n,
                       const twr_real *x0, twr_rollout_output *out);

/** twr_rollout_sensed() one member at a time, as a plain loop (the reference of the lanes, as
 *  twr_rollout_scalar() is of twr_rollout()); the same arguments, results and codes. */
int twr_rollout_sensed_scalar(const twr_params *plant, const twr_controller *ctrl,
                              const twr_rollout_config *cfg, const twr_sensed *sensed, size_t n,
                              const twr_real *x0, twr_rollout_output *out);

/* cffi-end */

#ifdef __cplusplus
}
#endif

#endif /* TWR_SENSED_H */
