/* Message tables of the error and status codes. */
#include "twr/twr.h"

int twr_precision_bits(void) { return (int)(sizeof(twr_real) * 8); }

const char *twr_error_message(int code) {
    switch (code) {
    case TWR_OK: return "ok";
    case TWR_ERR_NULL: return "a required pointer was NULL";
    case TWR_ERR_PARAM: return "a robot parameter is not a finite number in its range";
    case TWR_ERR_GAIN: return "a gain is not a finite number in its range";
    case TWR_ERR_GUARD: return "the singular guard must be in (0, k1 - 1)";
    case TWR_ERR_VARIANT: return "unknown LFB variant or controller kind";
    case TWR_ERR_CONFIG: return "a rollout setting is out of range";
    case TWR_ERR_THREADS: return "threads could not be started";
    default: return "unknown error code";
    }
}

const char *twr_ctrl_status_message(int status) {
    switch (status) {
    case TWR_CTRL_OK: return "ok";
    case TWR_CTRL_SINGULAR: return "singular: within the guard of |theta| = theta_tilde";
    case TWR_CTRL_NONFINITE: return "non-finite: NaN or inf in the state or the torque";
    default: return "unknown control status";
    }
}

const char *twr_sim_status_message(int status) {
    switch (status) {
    case TWR_SIM_COMPLETED: return "completed: reached t_final";
    case TWR_SIM_FELL: return "fell: |theta| reached the fall angle";
    case TWR_SIM_SINGULAR: return "singular: the control law reached its singularity guard";
    case TWR_SIM_NONFINITE: return "non-finite: state or torque became NaN or infinite";
    case TWR_SIM_NUMERICAL: return "numerical: the integration was unstable at this step (not a fall)";
    default: return "unknown rollout status";
    }
}
