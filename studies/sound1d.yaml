# Linear sound wave in 1-D (options/sound1d.opts: A = 1e-4, no viscosity, one crossing, M6): the
# convergence order of each kernel, formulation and integrator.
order: 2
name: sound1d
title: Sound wave, 1-D
about: >
  L1 norm of the velocity at t = 1 (one crossing) against the linear solution; N = R particles.
  Without dissipation the error is the kernel's truncation error plus the integrator's, so the
  order p measures the pair of them.
base: options/sound1d.opts
dim: 1
axes:
  scene_resolution: [32, 64, 128, 256, 512]
  kernel:
    m6: {sph_kernel: m6, sph_eta: 1.2348}
    m4: {sph_kernel: m4, sph_eta: 1.2348}
    c4: {sph_kernel: wendland_c4, sph_eta: 1.6}
    c6: {sph_kernel: wendland_c6, sph_eta: 2.2}
  formulation: {ssph: {sph_formulation: ssph}, disph: {sph_formulation: disph}}
  integrator:
    kdk: {ts_type: kdk}
    rk4: {ts_type: rk, ts_rk_type: 4}
    cvode_bdf: {integrator: cvode, cvode_method: bdf}
designs:
  kernels: [scene_resolution, kernel]
  formulations: {scene_resolution: all, formulation: all}
  c4_formulations: {scene_resolution: all, kernel: [c4], formulation: all}
  integrators: {scene_resolution: all, kernel: [m6, c4], integrator: all}
metrics:
  L1_velocity: errors.L1_velocity
  L1_density_perturbation: errors.L1_density_perturbation
error: L1_velocity
cost: cpu_seconds
quick:
  axes: {scene_resolution: [32, 64, 128]}
