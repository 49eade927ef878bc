/* The plant fixture's model: the paper's Bouc-Wen SAS plant (arm + spring + rotary MR damper), the same
 * equations and integrator as the Python simulator (models/kernel.py `_rates`, `_rk4_from`, `advance`,
 * driven by models/rig_model.py RigModel with its defaults):
 *
 *   J theta'' = -k1 theta - T_d + T_in,   T_d = (c1 + c2 i) omega + (alpha1 + alpha2 i) h,
 *   h' = delta omega - gamma |omega| h - beta omega |h|        (n = 1)
 *
 * J = 1, k1 = 109, c1 = 0.7, c2 = 1.5, alpha1 = alpha2 = 1, gamma = 1, beta = 873, delta = 700; no
 * current lag (i_eff = the commanded current), no drum torque (T_in = 0). One classical RK4 step of 1 ms
 * per tick with the current held over the step (the simulator's default: 1 substep at 1 kHz), in double
 * precision. Starts at rest at 5 deg. Encoder: 4096 counts/rev, count = round(theta / (2 pi / 4096)),
 * halves to even like Python's round().
 *
 * Plain C11 with no library calls: it builds for the board and natively (tests/test_plant.c).
 */
#ifndef SAS_PLANT_H
#define SAS_PLANT_H

#include <stdint.h>

#define PLANT_DT_S 1e-3
#define PLANT_THETA0_RAD 0.08726646259971647 /* math.radians(5.0) */
#define PLANT_COUNTS_PER_REV 4096

struct plant {
    double theta; /* arm angle [rad] */
    double omega; /* [rad/s] */
    double h;     /* Bouc-Wen hysteresis state */
    double i_eff; /* effective coil current [A] (= the last step's command: no lag) */
};

/* At rest at the release angle. */
void plant_reset(struct plant *p);
/* One 1 ms step with the coil current current_a held (clamped to >= 0, like the amplifier). */
void plant_step(struct plant *p, double current_a);
/* The arm encoder's count for the current angle (INT32_MAX when the state is not finite). */
int32_t plant_count(const struct plant *p);

#endif
