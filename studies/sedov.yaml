# Sedov-Taylor blast in 3-D (options/sedov.opts: SSPH, M4, Monaghan alpha 1 with Balsara, kdk at
# CFL 0.1, global time step): the shock radius against cost.
order: 5
name: sedov
title: Sedov–Taylor blast, 3-D
about: >
  The deficit of the peak density, |1 − ρ_peak/4| at t = 0.05 (the strong-shock compression of
  γ = 5/3 is 4; SPH smears the shell over a few smoothing lengths, so the deficit falls with
  resolution); N = R^3. The shock radius's relative error against the similarity solution is a second
  metric: it is the position of the peak of the binned density, quantised by the bins (100 across
  the half box: 1.4% of the radius), so below a few percent it is the bins' luck, not the scheme's.
base: options/sedov.opts
options: {output_interval: 1e9}
dim: 3
axes:
  scene_resolution: [16, 24, 32, 48]
  kernel: {m4: {sph_kernel: m4, sph_eta: 1.2348}, c4: {sph_kernel: wendland_c4, sph_eta: 1.6}}
  formulation: {ssph: {sph_formulation: ssph}, disph: {sph_formulation: disph}}
  switch:
    balsara: {av_switch: balsara}
    cullen_dehnen: {av_switch: cullen_dehnen}
    sphenix: {av_switch: sphenix, av_type: mg}
  conduction: {none: {ac_type: none}, price08: {ac_type: price08}}
designs:
  kernels: [scene_resolution, kernel]
  formulations: [scene_resolution, formulation]
  switches: {scene_resolution: [16, 32, 48], switch: all}
  conduction: {scene_resolution: [16, 32, 48], conduction: all}
metrics:
  peak_density_deficit: abs(1 - errors.peak_density / 4)
  shock_radius_error: errors.shock_radius_rel_error
error: peak_density_deficit
cost: cpu_seconds
quick:
  axes: {scene_resolution: [16, 24]}
