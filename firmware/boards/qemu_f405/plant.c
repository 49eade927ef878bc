/* The plant fixture's model; see plant.h. Written to follow models/kernel.py operation by operation (same
 * grouping of sums and products), so results agree with the Python simulator to rounding: numba may
 * contract a * b + c into a fused multiply-add there, C11 here does not. */
#include <stdint.h>

#include "plant.h"

/* The paper's Bouc-Wen plant (models/plant.py SASPlant.paper_bouc_wen, models/elements/bouc_wen.py). */
#define J 1.0
#define K1 109.0
#define C1 0.7
#define C2 1.5
#define ALPHA1 1.0
#define ALPHA2 1.0
#define GAMMA 1.0
#define BETA 873.0
#define DELTA 700.0

#define INV_J (1.0 / J) /* the kernel multiplies by 1/J */
#define TWO_PI (2.0 * 3.141592653589793)
#define COUNT_RAD (TWO_PI / PLANT_COUNTS_PER_REV)

static double fabs_(double x)
{
    return x < 0.0 ? -x : x;
}

struct rates {
    double theta, omega, h;
};

/* kernel._rates for this plant: i is the held command (no lag), T_in = 0, no extensions. */
static struct rates rates(double th, double om, double h, double i)
{
    double c = C1 + i * C2;
    double a = ALPHA1 + i * ALPHA2;
    double av = fabs_(om);
    double dh = DELTA * om - GAMMA * av * h - BETA * om * fabs_(h);
    double td = c * om + a * h;
    double spring = K1 * th;
    struct rates r = {om, (0.0 - spring - td) * INV_J, dh};
    return r;
}

void plant_reset(struct plant *p)
{
    p->theta = PLANT_THETA0_RAD;
    p->omega = 0.0;
    p->h = 0.0;
    p->i_eff = 0.0;
}

/* kernel.advance with one substep: kernel._rk4 with the current held at all four stages. */
void plant_step(struct plant *p, double current_a)
{
    double i = current_a > 0.0 ? current_a : 0.0; /* also maps NaN to 0 */
    const double hs = PLANT_DT_S;
    const double hh = 0.5 * hs;
    double th = p->theta, om = p->omega, h = p->h;
    struct rates k0 = rates(th, om, h, i);
    struct rates k1 = rates(th + hh * k0.theta, om + hh * k0.omega, h + hh * k0.h, i);
    struct rates k2 = rates(th + hh * k1.theta, om + hh * k1.omega, h + hh * k1.h, i);
    struct rates k3 = rates(th + hs * k2.theta, om + hs * k2.omega, h + hs * k2.h, i);
    double s = hs / 6.0;
    p->theta = th + s * (k0.theta + 2.0 * k1.theta + 2.0 * k2.theta + k3.theta);
    p->omega = om + s * (k0.omega + 2.0 * k1.omega + 2.0 * k2.omega + k3.omega);
    p->h = h + s * (k0.h + 2.0 * k1.h + 2.0 * k2.h + k3.h);
    p->i_eff = i;
}

/* Round half to even, as Python's round(); x finite and well inside the int32 range. */
static int32_t round_half_even(double x)
{
    int32_t n = (int32_t)x; /* toward zero */
    double frac = x - (double)n; /* exact, same sign as x */
    if (frac > 0.5 || (frac == 0.5 && (n & 1))) {
        n += 1;
    } else if (frac < -0.5 || (frac == -0.5 && (n & 1))) {
        n -= 1;
    }
    return n;
}

int32_t plant_count(const struct plant *p)
{
    double x = p->theta / COUNT_RAD;
    if (!(x > -2147483647.0 && x < 2147483647.0)) {
        return INT32_MAX; /* not finite (or absurd): what the Python rig reports for a non-finite angle */
    }
    return round_half_even(x);
}
