# Sod shock tube in 3-D (options/sod3d.opts: SSPH, M4 at eta 1.2348, Monaghan viscosity with the
# Balsara switch, kdk at CFL 0.1): error against cost over the kernel, formulation, viscosity switch,
# gradient estimator and integrator, each across resolution.
order: 1
name: sod3d
title: Sod shock tube, 3-D
about: >
  L1 norm of the density over 0.5 < x < 1.5 at t = 0.2 against the exact Riemann solution;
  R particles per unit length on the dense side (N = 4.5 R^3). Steps grow as N^(1/3) at a fixed CFL,
  so a cost exponent of 1 + 1/3 is what the global time step implies.
base: options/sod3d.opts
options: {output_interval: 1e9}
dim: 3
axes:
  scene_resolution: [16, 24, 32, 48, 64]
  kernel:
    m4: {sph_kernel: m4, sph_eta: 1.2348}
    c4: {sph_kernel: wendland_c4, sph_eta: 1.6}
    c6: {sph_kernel: wendland_c6, sph_eta: 2.2}
  formulation: {ssph: {sph_formulation: ssph}, disph: {sph_formulation: disph}}
  switch:                       # the viscosity form (Monaghan 1997 unless named) and its switch
    balsara: {av_switch: balsara}
    none: {av_switch: none}
    cullen_dehnen: {av_switch: cullen_dehnen}
    sphenix: {av_switch: sphenix, av_type: mg}
    compression: {av_switch: compression}
    reconstruct: {av_switch: none, av_reconstruct: linear_approaching}
    mg: {av_type: mg}
    vnr: {av_type: vnr, av_switch: none}
  conduction: {none: {ac_type: none}, price08: {ac_type: price08}}
  gradient: {kernel: {sph_gradient: kernel}, corrected: {sph_gradient: corrected}}
  integrator:
    kdk: {ts_type: kdk}
    rk4: {ts_type: rk, ts_rk_type: 4}
    ssp: {ts_type: ssp}
    arkode_erk: {integrator: arkode, arkode_rtol: 1e-3, arkode_atol: 1e-4}
    arkode_dirk: {integrator: arkode, arkode_method: dirk, arkode_rtol: 1e-3, arkode_atol: 1e-4}
    cvode_bdf: {integrator: cvode, cvode_method: bdf, cvode_rtol: 1e-3, cvode_atol: 1e-4}
  arrangement:                  # the lattice, or a FIRE glass tile (scripts/make_glass, M4 at eta 1.2348)
    lattice: {}
    glass: {scene_arrangement: glass, scene_glass: "glass:dim=3,n=16,kernel=m4,eta=1.2348"}
designs:
  kernels: {scene_resolution: all, kernel: all}
  formulations: {scene_resolution: [16, 32, 64], formulation: all}
  switches: {scene_resolution: [16, 32, 64], switch: all}
  conduction: {scene_resolution: [16, 32, 64], conduction: all}
  gradients: {scene_resolution: [16, 32, 64], gradient: all}
  integrators: {scene_resolution: [16, 32], integrator: all}
  arrangements: {scene_resolution: all, arrangement: all}
unpublished: [arrangements]  # runs with --design arrangements only (not in docs/tradeoffs.md)
metrics:
  L1_density: errors.L1_density
  L1_velocity: errors.L1_velocity
  L1_pressure: errors.L1_pressure
  energy_drift: abs(conservation.energy_rel_drift)
error: L1_density
cost: cpu_seconds
targets: [0.03, 0.02, 0.012]
quick:
  axes: {scene_resolution: [12, 16, 24]}
  designs:
    kernels: {scene_resolution: all, kernel: [m4, c4]}
    switches: {scene_resolution: [16], switch: [balsara, cullen_dehnen]}
    integrators: {scene_resolution: [16], integrator: all}
  targets: [0.04, 0.035, 0.03]
