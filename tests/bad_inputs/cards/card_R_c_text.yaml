# finhil plant card — the reference fin actuator (issue 2): a 150 W-class DC servo with a 100:1 spur train.
# SI units throughout (angles in rad). One key per symbol of the paper, eqs. (2)-(15); every key is required.
# Reference: docs/plant.md. Override any key at run time: `--set load.U=12`, `--set L=0`.
description: reference fin actuator (150 W-class DC servo, 100:1 spur train, eq. 14 load)

# Electrical, eqs. (5)-(7)
R_c: high
L: 0.082e-3         # armature inductance [H]; 0 reduces the model exactly to eq. (12)
K_t: 0.0302         # torque constant [N*m/A]
K_e: 0.0302         # back-EMF constant [V*s/rad]
# Amplifier: u = K_a u_c, |u_c| <= u_c_max, |u| <= V_supply
K_a: 2.4            # [V/V]
u_c_max: 10.0       # [V]
V_supply: 24.0      # [V]
# Mechanics, eqs. (2)-(4), (10)-(11)
I_m: 1.42e-5        # motor inertia [kg*m^2]
I_s1: 2.0e-6        # gear inertias [kg*m^2]
I_s2: 8.0e-6
I_s3: 2.0e-6
I_s4: 2.0e-5
I_L: 5.0e-3         # fin inertia [kg*m^2]
K1: 0.1             # gear ratios; theta_L = K1 K2 theta_m
K2: 0.1
theta_L_max: 0.5235987755982988   # mechanical fin limit [rad] (30 deg)
dt: 2.0e-5          # RK4 step [s] = 20 us ~ (L/R_c)/14 (docs/plant.md, "Choice of dt")

load:               # T_L = C_Q(theta_L, dtheta_L) * 1/2 rho_f A_R U^2, eq. (13)
  model: eq14       # eq14: d1 th + d2 th^3 ; eq15: d1 th + d2 th^2 + d3 dth + d4 dth^2 + d5
  d1: 0.0756        # [1/rad]       (paper's experimental value)
  d2: -0.6710       # [1/rad^3]     (paper's experimental value)
  d3: 0.0           # [s/rad]       (eq15 only)
  d4: 0.0           # [s^2/rad^2]   (eq15 only)
  d5: 0.0           # [-]           (eq15 only)
  rho_f: 1025.0     # sea water density [kg/m^3]
  A_R: 0.02         # fin area [m^2]
  U: 15.0           # nominal flow speed [m/s]

box:                # uncertainty box the controllers may assume (Assumption 2)
  d1_min: 0.0378    # d1, d2: nominal +-50 %
  d1_max: 0.1134
  d2_min: -1.0065
  d2_max: -0.3355
  d3_min: -0.002    # d3..d5 (absent from eq. 14): small absolute bounds, see docs/plant.md
  d3_max: 0.002
  d4_min: -0.001
  d4_max: 0.001
  d5_min: -0.001
  d5_max: 0.001
  U_min: 10.0       # [m/s]
  U_max: 20.0       # [m/s]

pot:                # potentiometer
  shaft: fin        # fin | motor
  range_min: -0.6108652381980153   # angle at count 0 [rad] (-35 deg)
  range_max: 0.6108652381980153    # angle at full scale [rad] (+35 deg)
  adc_bits: 12
  offset: 0.0       # [rad]
  gain_error: 0.0   # relative
  noise_sigma: 0.0  # [rad]
  rate_hz: 1000.0

tach:               # tachometer on the motor shaft
  present: true
  volts_per_krpm: 3.0
  v_range: 10.0     # +- full scale [V]
  adc_bits: 12      # signed
  noise_sigma: 0.0  # [V]
  ripple_amplitude: 0.0   # [V]
  ripple_per_rev: 12.0    # ripple cycles per motor revolution
  rate_hz: 1000.0

extras:             # what a real fin has; each off by default
  viscous_friction: 0.0          # b_v [N*m*s/rad] at the motor
  coulomb_friction: 0.0          # T_c [N*m] at the motor, T_c tanh(w_m / w_s)
  coulomb_velocity_scale: 0.1    # w_s [rad/s]
  backlash: 0.0                  # total gear backlash at the fin [rad]
  backlash_stiffness: 2.0e4      # gear mesh stiffness at the fin [N*m/rad]
  backlash_damping: 2.0          # gear mesh damping at the fin [N*m*s/rad]
  end_stops: false               # stops at +-theta_L_max
  end_stop_stiffness: 1.0e5      # [N*m/rad] at the fin (stall torque 242 N*m -> 2.4 mrad)
  end_stop_damping: 20.0         # [N*m*s/rad] at the fin
  amplifier_lag_tau: 0.0         # first-order lag [s]
