# saldarriaga_panda_circle.yaml with a null-space stiffness and damping: the same Panda, pose,
# K_C, C_C and circle (Saldarriaga et al. §5), and joint terms that act on the self-motion only,
#
#   K_q += NᵀK_n N,   C_q += NᵀD_n N,   N = I − J̄J,   J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹ (dynamically consistent),
#
# re-evaluated at every tick of the simulation with the posture q_d(t) of the circle's joint
# reference.  At q the self-motion q = z s (z the unit null vector of J, zᵀMz = 0.157 kg·m²)
# decouples from the hand (J M⁻¹Nᵀ = 0), so the six Cartesian modes are those of
# saldarriaga_panda_circle.yaml and the ZP mode becomes s̈ + (d/m) ṡ + (k/m) s = 0 with
# k = zᵀK_n z = 20 N·m/rad and d = zᵀD_n z = 3.5 N·m·s/rad: ω_n = 11.3 rad/s, ζ = 0.99.
#
#   impedance-synth solve problems/saldarriaga_panda_circle_nullspace.yaml       # no zero mode
#   impedance-synth simulate problems/saldarriaga_panda_circle_nullspace.yaml    # self-motion held
#
# Over the 13 s circle (the simulation's metric self_motion), without -> with the term:
#   max null-space drift ‖(I − J⁺J)(q − q_d)‖   0.428 rad -> 0.0012 rad
#   max joint deviation max_i |q_i − q_d,i|      0.309 rad -> 0.0061 rad
#   hand's peak tracking error x, y, z           5.7, 2.0, 6.5 mm -> 0.93, 0.38, 0.10 mm
# (the hand's error was mostly the self-motion's second-order effect, as the circle problem says).
name: saldarriaga_panda_circle_nullspace
method: modal
description: Saldarriaga et al. §5 - Panda circle tracking with a null-space stiffness and damping (no ZP mode)
robot: panda
q: [0, "-pi/4", 0, "-3*pi/4", 0, "pi/2", "pi/4"]
frame: panda_hand_tcp
K_C: [3000, 5000, 12000, 100, 150, 100]   # N/m, N·m/rad (§5)
C_C: [20, 30, 40, 12, 22, 0.75]           # N·s/m, N·m·s/rad (§5.2)
mapping: complete
nullspace:
  stiffness: 20     # K_n = 20 I, N·m/rad
  damping: 3.5      # D_n = 3.5 I, N·m·s/rad: ζ = 0.99 for the self-motion at q
simulation:
  name: circle
  duration: 13.0
  control_rate: 1000
  reference: {type: circle, radius: 0.1, period: "13/3", plane: xy, ramp: 0.5}
