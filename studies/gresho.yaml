# Gresho-Chan vortex in 2-D (options/gresho.opts: DISPH, M4 at eta 1.2348, SPHENIX): how kernel,
# formulation, switch and gradient estimator buy accuracy of a steady rotating flow.
order: 4
name: gresho
title: Gresho–Chan vortex, 2-D
about: >
  Binned L1 norm of v_phi at t = 1 against the steady exact profile (50 radial bins); N = R^2.
  The error is the particle noise's and the viscosity's, which is why it converges slowly.
base: options/gresho.opts
options: {output_interval: 1e9}
dim: 2
axes:
  scene_resolution: [32, 64, 128]
  kernel: {m4: {sph_kernel: m4, sph_eta: 1.2348}, c4: {sph_kernel: wendland_c4, sph_eta: 1.6}}
  formulation: {disph: {sph_formulation: disph}, ssph: {sph_formulation: ssph}}
  switch:
    sphenix: {av_switch: sphenix}
    cullen_dehnen: {av_switch: cullen_dehnen}
    balsara: {av_switch: balsara}
    compression: {av_switch: compression}
    reconstruct: {av_switch: none, av_reconstruct: linear}
  gradient: {kernel: {sph_gradient: kernel}, corrected: {sph_gradient: corrected}}
  arrangement:                  # the lattice, or a FIRE glass tile (scripts/make_glass, M4 at eta 1.2348)
    lattice: {}
    glass: {scene_arrangement: glass, scene_glass: "glass:dim=2,n=64,kernel=m4,eta=1.2348"}
designs:
  kernels: [scene_resolution, kernel]
  formulations: [scene_resolution, formulation]
  switches: [scene_resolution, switch]
  gradients: [scene_resolution, gradient]
  c4_corrected: {scene_resolution: all, kernel: [c4], gradient: [corrected]}
  arrangements: {scene_resolution: all, arrangement: all}
unpublished: [arrangements]  # runs with --design arrangements only (not in docs/tradeoffs.md)
metrics:
  L1_vphi_binned: errors.L1_vphi_binned
  L1_vphi: errors.L1_vphi
error: L1_vphi_binned
cost: cpu_seconds
targets: [0.15, 0.05, 0.02]
quick:
  axes: {scene_resolution: [16, 32]}
