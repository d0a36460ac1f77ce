# The Imaeda-Inutsuka velocity separation on the Gresho-Chan vortex (options/gresho.opts): the
# resolution convergence of the physics error with and without the scheme, with realisations as
# error bars, and the scheme's settings (lambda, level, form, lambda mode) at 64^2.
order: 10
name: ii_gresho
title: Velocity separation on the Gresho vortex, 2-D
about: >
  Binned L1 of v_phi at t = 1; three realisations (the lattice displaced by up to 1e-3 of the
  spacing, seeds 1–3) per configuration: the table's ± is their standard deviation. At a fixed η
  the neighbour number is fixed too (≈ π (2η)² ≈ 19 for M4 at 1.2348, 32 for Wendland C4 at 1.6),
  so the kernel axis is the fixed-neighbour-number comparison (Wendland C4 at 32² and 64² only:
  with the scheme, one C4 run at 128² costs about 6 minutes of CPU). 256² is not in the map: one
  run with the scheme costs about 25 minutes of CPU there.
base: options/gresho.opts
options: {output_interval: 1e9}
dim: 2
axes:
  scene_resolution: [32, 64, 128]
  scheme:
    none: {velocity_separation: none}
    ii: {velocity_separation: ii}
  kernel: {m4: {sph_kernel: m4, sph_eta: 1.2348}, c4: {sph_kernel: wendland_c4, sph_eta: 1.6}}
  lambda: {"0.01": {ii_lambda: 0.01}, "0.001": {ii_lambda: 0.001}, "0.1": {ii_lambda: 0.1}, "1": {ii_lambda: 1}}
  level: {"0": {ii_level: 0}, "1": {ii_level: 1}}
  form: {filter: {ii_form: filter}, mass_matrix: {ii_form: mass_matrix}}
  lambda_mode: {constant: {ii_lambda_mode: constant}, compression: {ii_lambda_mode: compression}}
designs:
  convergence: [scene_resolution, scheme]
  kernel_c4: {scene_resolution: [32, 64], scheme: all, kernel: [c4]}
  lambda: {scene_resolution: [64], scheme: [ii], lambda: all}
  level: {scene_resolution: [64], scheme: [ii], level: all}
  form: {scene_resolution: [64], scheme: [ii], form: all}
  lambda_mode: {scene_resolution: [64], scheme: [ii], lambda_mode: all}
realisations: {count: 3, seed: scene_seed, options: {scene_jitter: 1e-3}}
metrics:
  L1_vphi_binned: errors.L1_vphi_binned
  L1_vphi: errors.L1_vphi
error: L1_vphi_binned
cost: cpu_seconds
targets: [0.15, 0.1, 0.05]
quick:
  axes: {scene_resolution: [16, 32]}
  realisations: {count: 2}
  designs:
    convergence: [scene_resolution, scheme]
