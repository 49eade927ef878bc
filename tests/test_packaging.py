"""The installed packages are this project's, and the console script works."""

from __future__ import annotations

import subprocess
import sys

import control


def test_control_is_this_projects_package_not_python_control():
    # python-control also installs a top-level "control"; if it shadows ours, everything else is wrong.
    assert getattr(control, "SAS_RIG_PACKAGE", None) == "sas-rig", (
        f"'import control' resolved to {control.__file__}, which is not the SAS rig's control package "
        f"(python-control installed in the same environment?). Uninstall it or use a separate venv.")


def test_rig_help_lists_subcommands_with_examples():
    out = subprocess.run([sys.executable, "-m", "rig.cli", "--help"], capture_output=True, text=True, check=True)
    assert "experiment" in out.stdout
    assert "examples:" in out.stdout
    sub = subprocess.run([sys.executable, "-m", "rig.cli", "experiment", "--help"], capture_output=True,
                         text=True, check=True)
    assert "rig experiment drop" in sub.stdout
