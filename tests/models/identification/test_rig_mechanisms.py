"""The rig mechanism library: declared once, checked at import; an incomplete declaration fails loudly."""

from __future__ import annotations

import pytest

from models.errors import ParameterError
from models.identification.fit import SystemFit, spec
from models.identification.model import SystemModel
from models.identification.params import ParamSpec
from models.identification.rig_mechanism import RigMechanism, always
from models.identification.rig_mechanisms import MECHANISMS, check_library
from models.plant import SASPlant


def test_every_mechanism_parameter_is_fittable_with_its_declaration():
    for m in MECHANISMS:
        for p in m.params:
            assert spec(p.name) is p
        assert m.start_points() and all(len(s) == len(m.params) for s in m.start_points())


def test_a_parameter_without_starting_values_fails_at_declaration():
    with pytest.raises(ParameterError, match="starting values"):
        RigMechanism("new_effect", "a new effect with no starts", (ParamSpec("extensions.torque_offset_nm", "N m",
                                                                             -1.0, 1.0),), always)


def test_a_parameter_the_model_does_not_have_fails_the_library_check():
    bad = RigMechanism("warp_drive", "a parameter the plant does not have",
                       (ParamSpec("extensions.warp_factor", "1", 0.0, 9.0, starts=(1.0,)),), always)
    with pytest.raises(ParameterError, match="'extensions.warp_factor' is not a parameter of the rig model"):
        check_library(MECHANISMS + (bad,))


def test_two_mechanisms_cannot_own_one_parameter():
    twin = RigMechanism("preload", "the same torque offset under another name",
                        (ParamSpec("extensions.torque_offset_nm", "N m", -5.0, 5.0, starts=(0.1,)),), always)
    with pytest.raises(ParameterError, match="already declared by mechanism 'torque_offset'"):
        check_library(MECHANISMS + (twin,))


def test_an_unknown_name_is_an_error_not_a_skipped_candidate():
    with pytest.raises(ParameterError, match="cannot fit 'extensions.nothing'"):
        SystemFit(SystemModel(SASPlant.paper_bouc_wen()), ["extensions.nothing"])
