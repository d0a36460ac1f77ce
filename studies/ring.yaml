# Keplerian ring around a point mass (options/ring.opts, Cullen-Dehnen, c = 0.05): how many orbits the
# ring stays intact, per CPU second, over 8 orbits.
order: 8
name: ring
title: Keplerian ring, 2-D
about: >
  The error is 1 / (orbits the ring stays intact), the survival capped at the 8 orbits run
  (errors.survival_orbits, METHODS §6.10: displaced-particle fraction and v_phi deviation);
  orbits per CPU second is a second metric. N ≈ 9.4 R^2. The break-up is the sheared particle
  arrangement's instability (docs/results.md), so resolution buys little; strong viscosity on
  reconstructed velocities does.
base: options/ring.opts
options: {ts_max_time: 50.26548245743669, output_interval: 3.141592653589793}
dim: 2
axes:
  scene_resolution: [16, 24]
  dissipation:
    cullen_dehnen: {av_switch: cullen_dehnen}
    inviscid: {av_type: none, av_switch: none}
    balsara: {av_switch: balsara}
    reconstruct_c4: {av_switch: none, av_reconstruct: linear, av_alpha: 4, sph_kernel: wendland_c4, sph_eta: 1.6}
    cd_floor_c6: {av_switch: cullen_dehnen, av_reconstruct: linear, av_alpha_min: 4, av_alpha_max: 8,
                  sph_kernel: wendland_c6, sph_eta: 2.8}
  formulation: {ssph: {sph_formulation: ssph}, disph: {sph_formulation: disph}}
designs:
  dissipation: [scene_resolution, dissipation]
  formulations: [scene_resolution, formulation]
metrics:
  inverse_survival: 1 / errors.survival_orbits
  survival_orbits: errors.survival_orbits
  orbits_per_second: errors.survival_orbits / wall_seconds
  nu_eff: errors.nu_eff
error: inverse_survival
cost: cpu_seconds
targets: [0.4, 0.25, 0.13]
quick:
  axes: {scene_resolution: [16]}
