# An industrial ball mill: 5 m inside the liners, 6 m long, steel balls, 75 % of critical.
# The mill size, speed and filling follow the 5 m ball mill of the DEM study of
# P. W. Cleary, "Charge behaviour and power consumption in ball mills: sensitivity to mill
# operating conditions, liner geometry and charge composition", Int. J. Miner. Process.
# 63 (2001) 79-114 [Cleary 2001]; the lifter profile, the ball size distribution and the
# material data are typical values for such mills [ours], not the study's.
# Full mill: about 1.9e5 balls. A 3D slice of the same mill:
#   millac simulate configs/industrial_ball_mill.yaml -o slice.h5 --set mill.length_m=0.5
mill:
  diameter_m: 5.0              # [Cleary 2001] 5 m ball mill
  length_m: 6.0                # [ours] L/D = 1.2, a usual overflow ball mill
  speed_fraction_critical: 0.75  # [Cleary 2001] 75 % of N_c = 42.3/sqrt(D - d) = 19.0 rpm
  gravity_m_s2: 9.81
  lifters:
    count: 40                  # [ours] lifter pitch 0.39 m, ~3x the lifter height
    height_m: 0.12             # [ours] wave/rail liners of 0.1-0.15 m
    thickness_m: 0.08          # [ours] bar width
    angle_deg: 90              # [ours] radial faces (--engine lammps writes radial bars only)
    offset_deg: 0
charge:
  filling: 0.30                # [Cleary 2001] 30 % of the mill volume (bulk)
  porosity: auto               # 0.40 in 3D
  ball_diameter_m: 0.06        # [ours] mean of a 40-80 mm make-up charge
  ball_diameter_spread: 0.05   # [ours] relative standard deviation of the diameter
  ball_density_kg_m3: 7800     # steel
contact:
  model: hertz_mindlin         # from material properties (docs/dem.md)
  youngs_modulus_pa: 200.0e9   # steel balls
  poisson_ratio: 0.29
  restitution: 0.5             # [ours] steel on steel in a wet charge, 0.3-0.6 in DEM studies
  wall_youngs_modulus_pa: 200.0e9  # steel liners (rubber liners: about 0.01e9)
  wall_poisson_ratio: 0.29
  friction: 0.5                # [ours]
  rolling_friction: 0.0        # no rolling resistance for steel spheres
  clamp_normal_force: true
simulation:
  dimensions: 3
  duration_s: 2                # recorded, after settling (0.6 revolutions)
  settle_s: 3
  dt_s: auto                   # a fraction of the Hertz contact time at the highest impact speed
  dt_fraction: 0.05            # [ours] 4.2e-6 s, ~22 steps a contact, below 0.2 Rayleigh times
                               # (the default 0.01 gives 8.4e-7 s and 0.3 % restitution error)
  seed: 0
output:
  shell_bins: 72
  load_rate_hz: 25600          # [ours] auto asks for 128 kHz (10 samples per shortest contact)
  snapshot_rate_hz: 5
microphones:
  theta_deg: [4.5]             # between two lifters
