# Sinusoidal shear flow in 2-D (options/shear.opts: Wendland C4 at eta 1.6, Cullen-Dehnen): the
# numerical viscosity nu_eff of each dissipation setting (the exact flow is inviscid).
order: 6
name: shear
title: Sinusoidal shear flow, 2-D
about: >
  |nu_eff| from the decay of the shear mode to t = 2 (the exact value is 0: any decay is the
  scheme's viscosity; at the inviscid floor nu_eff is particle noise and either sign); N = R^2.
base: options/shear.opts
dim: 2
axes:
  scene_resolution: [32, 64, 128]
  dissipation:
    cullen_dehnen: {av_switch: cullen_dehnen}
    balsara: {av_switch: balsara}
    plain: {av_switch: none}
    reconstruct: {av_switch: none, av_reconstruct: linear}
    sphenix: {av_switch: sphenix}
  kernel: {c4: {sph_kernel: wendland_c4, sph_eta: 1.6}, m4: {sph_kernel: m4, sph_eta: 1.2348}}
designs:
  dissipation: [scene_resolution, dissipation]
  kernels: [scene_resolution, kernel]
metrics:
  nu_eff_abs: abs(errors.nu_eff)
  velocity_noise: errors.velocity_noise
error: nu_eff_abs
cost: cpu_seconds
quick:
  axes: {scene_resolution: [32]}
