"""c(i) or alpha(i) not affine in current (magnetic saturation of the MR fluid); needs three current levels:
with 0 and 1 A only, i^2 = i and the quadratic terms are absorbed by c2 and alpha2."""

from models.identification.params import ParamSpec
from models.identification.rig_mechanism import RigMechanism, needs_three_currents

MECHANISM = RigMechanism(
    "current_nonlinearity", "c(i) or alpha(i) not affine in current (magnetic saturation of the MR fluid)",
    (ParamSpec("extensions.alpha_quadratic", "1/A^2", -5.0, 5.0, "lin", 0.1, (0.1, -0.1), "alpha_q in alpha(i)"),
     ParamSpec("extensions.c_quadratic", "N m s/(rad A^2)", -10.0, 10.0, "lin", 0.1, (0.1, -0.1), "c_q in c(i)")),
    needs_three_currents("current_nonlinearity"))
