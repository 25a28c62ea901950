config: cases/pf.yaml
seed: 123
no_jit: false
gpu: -1
dtype: float64
xla_mem_fraction: 0.75
case:
  source: pf.py
  mode: sim
  dim: 2
  dx: 0.025
  state0_path: null
  state0_keys:
  - r
  r0_type: cartesian
  r0_noise_factor: 0.0
  g_ext_magnitude: 1000.0
  viscosity: 100.0
  u_ref: 1.25
  c_ref_factor: 10.0
  rho_ref: 1.0
  T_ref: 1.0
  kappa_ref: 0.0
  Cp_ref: 0.0
  special:
    L: 0.4
    H: 1.0
  name: pf
  c_ref: 12.5
  p_ref: 156.25
  p_bg: 0.0
  num_particles_max: 736
  pbc:
  - true
  - true
  - true
  bounds:
  - - 0.0
    - 0.4
  - - 0.0
    - 1.15
solver:
  name: SPH
  tvf: 0.0
  cfl: 0.25
  density_evolution: false
  density_renormalize: false
  dt: 5.0e-07
  t_end: 0.01
  artificial_alpha: 0.0
  free_slip: false
  eta_limiter: 3
  kappa: 0
  n_walls: 3
  heat_conduction: false
  is_bc_trick: true
  sequence_length: 20000
kernel:
  name: QSK
  h_factor: 1.0
eos:
  name: Tait
  gamma: 1.0
  p_bg_factor: 0.0
nl:
  backend: jaxmd_vmap
  num_partitions: 1
io:
  write_type:
  - vtk
  write_every: 2000
  data_path: /work/scratch/jaxsph_out/
  print_props:
  - Ekin
  - u_max
