# The Imaeda-Inutsuka velocity separation on the sinusoidal shear (options/shear.opts): nu_eff with
# and without the scheme across resolution, at a fixed alpha = 1 (where the viscosity acts on the
# resolved shear) and with the Cullen-Dehnen switch, three realisations each.
order: 9
name: ii_shear
title: Velocity separation on the sinusoidal shear, 2-D
about: >
  |nu_eff| from the decay of the shear mode to t = 2; three realisations (lattice displaced by up to
  1e-3 of the spacing) per configuration. The shear mode is an eigenvector of the smoothing
  operator S, so the scheme carries the same resolved shear as the particles do: on this metric it
  is expected to change nothing (docs/results.md, issue 6's sweep).
base: options/shear.opts
dim: 2
axes:
  scene_resolution: [32, 64, 128]
  scheme:
    none: {velocity_separation: none}
    ii: {velocity_separation: ii}
  dissipation:
    cullen_dehnen: {av_switch: cullen_dehnen}
    alpha1: {av_switch: none}
  lambda: {"0.01": {ii_lambda: 0.01}, "0.1": {ii_lambda: 0.1}, "1": {ii_lambda: 1}}
  level: {"0": {ii_level: 0}, "1": {ii_level: 1}}
designs:
  convergence: [scene_resolution, scheme, dissipation]
  lambda: {scene_resolution: [64], scheme: [ii], dissipation: [alpha1], lambda: all}
  level: {scene_resolution: [64], scheme: [ii], dissipation: [alpha1], level: all}
realisations: {count: 3, seed: scene_seed, options: {scene_jitter: 1e-3}}
metrics:
  nu_eff_abs: abs(errors.nu_eff)
  velocity_noise: errors.velocity_noise
error: nu_eff_abs
cost: cpu_seconds
quick:
  axes: {scene_resolution: [32]}
  realisations: {count: 2}
