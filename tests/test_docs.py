"""The documentation site builds with warnings as errors (``make docs``), notebooks executed.

The build runs into a temporary folder; every notebook of ``notebooks/`` is executed
(``nb_execution_mode = "force"``), and a failing cell fails the build (``nb_execution_raise_on_error``).
This is the suite's run of the notebooks (which assert their own findings in cells): the docs
packages come with the dev extra, so a missing one is a failure, not a skip.
"""

import os
import subprocess
import sys

import pytest
from paths import ROOT


@pytest.mark.slow
@pytest.mark.notebook
def test_docs_build_without_warnings(tmp_path):
    out = tmp_path / "html"
    run = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q",
                          str(ROOT / "docs"), str(out)],
                         capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})
    assert run.returncode == 0, run.stderr[-6000:]
    for page in ("index", "getting_started", "spec", "cli", "methods/hinf", "api/testing", "export",
                 "notebooks/your_own_arm", "notebooks/conservatism",
                 "notebooks/larby_simulation", "notebooks/flexible_joint"):
        assert (out / f"{page}.html").is_file(), page
    spec = (out / "spec.html").read_text()
    assert "max_jacobian_condition" in spec and "control_rate" in spec
