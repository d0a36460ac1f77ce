# Kelvin-Helmholtz instability, McNally et al. (2012) set-up (options/kh_mcnally.opts: DISPH,
# Wendland C4 at eta 1.6, Cullen-Dehnen): the mode amplitude at t = 1.5 against this code's own run
# at twice the finest resolution.
order: 7
name: kh
title: Kelvin–Helmholtz (McNally), 2-D
about: >
  |M(1.5) / M_ref(1.5) − 1| with M the McNally et al. (2012) mode amplitude and M_ref that of the
  base settings at R = 256 (the reference run); N = 1.5 R^2. A self-convergence error: it says how
  far a run is from the resolved growth, not from the exact one.
base: options/kh_mcnally.opts
options: {output_interval: 1e9}
dim: 2
reference: {scene_resolution: 256}
axes:
  scene_resolution: [32, 64, 128]
  formulation: {disph: {sph_formulation: disph}, ssph: {sph_formulation: ssph}}
  kernel: {c4: {sph_kernel: wendland_c4, sph_eta: 1.6}, m4: {sph_kernel: m4, sph_eta: 1.2348}}
  switch:
    cullen_dehnen: {av_switch: cullen_dehnen}
    sphenix: {av_switch: sphenix}
    balsara: {av_switch: balsara}
designs:
  formulations: [scene_resolution, formulation]
  kernels: [scene_resolution, kernel]
  switches: {scene_resolution: [32, 64], switch: all}
metrics:
  mode_amplitude_error: abs(errors.mode_amplitude / ref.errors.mode_amplitude - 1)
  mode_amplitude: errors.mode_amplitude
error: mode_amplitude_error
cost: cpu_seconds
quick:
  axes: {scene_resolution: [16, 32]}
  reference: {scene_resolution: 64}
  designs:
    formulations: [scene_resolution, formulation]
