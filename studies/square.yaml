# Hydrostatic square in 2-D (options/square.opts: DISPH, M4, Monaghan alpha 0.8, density contrast 4):
# the spurious surface tension of SSPH against DISPH, and what kernel and gradient add.
order: 3
name: square
title: Hydrostatic square, 2-D
about: >
  Mean |P - P0|/P0 at t = 4 (the pressure blip at the contact that SSPH's surface tension drives);
  N = 1.25 R^2 (equal masses: the dense square at R, the light medium at R/2 per unit length).
base: options/square.opts
options: {output_interval: 1e9}
dim: 2
axes:
  scene_resolution: [32, 64, 128]
  formulation: {disph: {sph_formulation: disph}, ssph: {sph_formulation: ssph}}
  kernel: {m4: {sph_kernel: m4, sph_eta: 1.2348}, c4: {sph_kernel: wendland_c4, sph_eta: 1.6}}
  gradient: {kernel: {sph_gradient: kernel}, corrected: {sph_gradient: corrected}}
  arrangement:                  # the lattice, or a FIRE glass tile (scripts/make_glass, M4 at eta 1.2348)
    lattice: {}
    glass: {scene_arrangement: glass, scene_glass: "glass:dim=2,n=64,kernel=m4,eta=1.2348"}
designs:
  formulations: [scene_resolution, formulation, kernel]
  gradients: [scene_resolution, formulation, gradient]
  arrangements: {scene_resolution: all, arrangement: all}
unpublished: [arrangements]  # runs with --design arrangements only (not in docs/tradeoffs.md)
metrics:
  mean_dP_over_P: errors.mean_dP_over_P
  heavy_inside_fraction: errors.heavy_inside_fraction
error: mean_dP_over_P
cost: cpu_seconds
targets: [0.03, 0.01, 0.005]
quick:
  axes: {scene_resolution: [24, 48]}
  designs:
    formulations: [scene_resolution, formulation]
