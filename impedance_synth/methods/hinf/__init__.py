"""``method: hinf`` — Larby & Forni's passivity-preserving H∞ design, as a method module.

* `schema` is the spec (in `impedance_synth.methods.schema` with the fields every method shares),
* `method` builds the plants, synthesises, verifies and assembles the `HinfResult` (`result`),
* `report` prints it.
"""

from impedance_synth.methods.hinf.method import (PROVENANCE, gain_limits_of, load_spec, parse_spec, print_result,
                                                solve, solve_file, verify)
from impedance_synth.methods.hinf.result import HinfResult, PoseResult

__all__ = ["PROVENANCE", "HinfResult", "PoseResult", "gain_limits_of", "load_spec", "parse_spec", "print_result",
           "solve", "solve_file", "verify"]
