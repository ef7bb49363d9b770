# Saldarriaga, Patiño, Helguero & Kao, "Joint-Based Robotic Impedance Control Transformations: An
# Experimental Study", §5: the Panda at q0 = [0, -π/4, 0, -3π/4, 0, π/2, π/4] rad with the
# Cartesian stiffness K_C and damping C_C of §5, mapped to joint space by eqs (18)-(19) at the
# hand (panda_hand_tcp).  Unlike saldarriaga_panda_modal.yaml, the inertia and the Jacobian are
# those of our Panda model (example-robot-data), so the modal table differs from the paper's
# (its M comes from the real robot), and the arm can be simulated.
#
#   impedance-synth solve problems/saldarriaga_panda_circle.yaml            # modes of the mapping
#   impedance-synth compare problems/saldarriaga_panda_circle.yaml --variants complete,classical
#
# The simulation tracks the paper's circle in the horizontal plane: radius 0.1 m, one turn every
# 13/3 s, 13 s (three turns), the joint reference from closed-loop inverse kinematics, the joint
# gains re-mapped at every 1 kHz tick with (complete) or without (classical) K_B = JᵀC_C J̇.
# K_q = JᵀK_C J and C_q = JᵀC_C J have rank 6: the one redundant degree of freedom (the ZP mode)
# has neither stiffness nor damping, and the arm's self-motion drifts up to ~0.4 rad from the
# reference over the run; the hand's tracking error of a few millimetres is mostly its
# second-order effect, not the Cartesian spring's deflection.
name: saldarriaga_panda_circle
method: modal
description: Saldarriaga et al. §5 - Panda joint-based Cartesian impedance, circle tracking with and without K_B
robot: panda
q: [0, "-pi/4", 0, "-3*pi/4", 0, "pi/2", "pi/4"]
frame: panda_hand_tcp
K_C: [3000, 5000, 12000, 100, 150, 100]   # N/m, N·m/rad (§5)
C_C: [20, 30, 40, 12, 22, 0.75]           # N·s/m, N·m·s/rad (§5.2)
mapping: complete
simulation:
  name: circle
  duration: 13.0
  control_rate: 1000
  reference: {type: circle, radius: 0.1, period: "13/3", plane: xy, ramp: 0.5}
