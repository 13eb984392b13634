# The lab mill of Hosseini et al., Minerals Engineering 24 (2011) 1440-1447, Table 1.
# Values the paper gives are marked [paper]; the choices it leaves open are marked [ours].
mill:
  diameter_m: 1.524            # [paper] 152.4 cm inner diameter
  length_m: 0.3048             # [paper] 30.5 cm
  speed_rpm: 24                # [paper] 24 rpm = 68.9 % of N_c = 42.3/sqrt(D - d) = 34.85 rpm
  gravity_m_s2: 9.81
  lifters:
    count: 12                  # [paper]
    height_m: 0.05             # [ours] the paper gives no lifter size
    thickness_m: 0.012         # [ours]
    angle_deg: 90              # [paper] radial faces
    offset_deg: 0              # [ours] a lifter at the mill-frame theta = 0
    profile: rectangular       # [ours] plates; round bars give the paper's order-12 peak (README)
charge:
  filling: 0.30                # [paper] 30 % of the mill volume (bulk)
  porosity: auto               # [ours] 0.40 in 3D (1475 balls), 0.18 areal in 2D (223 disks)
  ball_diameter_m: 0.0506      # [paper] birch balls
  ball_diameter_spread: 0.0
  ball_density_kg_m3: 490      # [paper]
contact:
  normal_stiffness_n_m: 10000      # [paper] k_n
  tangential_stiffness_n_m: 20000  # [paper] k_t
  normal_damping_ratio: 0.3        # [paper]
  tangential_damping_ratio: 0.4    # [paper]
  friction: 0.5                    # [paper]
  clamp_normal_force: true         # [ours] no attractive dashpot force
simulation:
  dimensions: 2                # [ours] 2D slice by default (axially uniform); 3 for the full mill
  duration_s: 30               # recorded, after settling (12 revolutions at 24 rpm)
  settle_s: 5
  dt_s: auto                   # a fraction (dt_fraction) of the shortest contact period
  seed: 0
output:
  shell_bins: 72               # 5 degree bins in the mill frame
  load_rate_hz: auto
  snapshot_rate_hz: 20
microphones:
  theta_deg: [7.5]             # [ours] between two lifters (the paper does not give it)
materials:                     # for `synth --pulse hertz` only
  ball_youngs_modulus_pa: 12.0e9   # birch along the grain
  ball_poisson_ratio: 0.3
  shell_youngs_modulus_pa: 200.0e9 # steel shell
  shell_poisson_ratio: 0.29
