"""``method: hinf`` — Larby & Forni's passivity-preserving H∞ design, as a method module.

* `schema` is the spec (in `impedance_synth.methods.schema` with the fields every method shares),
* `method` builds the plants, synthesises, verifies and assembles the `HinfResult` (`result`),
* `report` prints it.
"""

from impedance_synth.methods.hinf.method import (PROVENANCE, gain_limits_of, print_result, solve, solve_file,
                                                verify)

__all__ = ["PROVENANCE", "gain_limits_of", "print_result", "solve", "solve_file", "verify"]
