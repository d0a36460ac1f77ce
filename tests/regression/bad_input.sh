#!/usr/bin/env bash
# Issue 2, acceptance 8: bad input gets one clear line naming the option or file, a non-zero exit
# and no output directory.
# Spread: no physics figure is checked here, only messages, exit codes and files. The one case whose
# outcome hung on the first steps' round-off (CVODE collapsing or giving up) is replaced by a deterministic
# one below; the CVODE case kept gave up at t = 0 in every realisation, and the
# velocity-separation failure count is 3 in every one (scripts/threshold_spread).
source "$(dirname "$0")/common.sh"
expect_error "-sph_kernel" -sph_kernel gauss
expect_error "-scene" -scene nowhere
expect_error "-sph_formulation" -sph_formulation magic
expect_error "-scene_resolution" -scene_resolution 0
expect_error "-sph_eta" -sph_eta -1
expect_error "-scene_width" -scene ring -scene_width 0.5
expect_error "-scene_width" -scene ring -scene_variant annulus -scene_width 0.2
expect_error "-eos_ambient_pressure" -eos_ambient_pressure -1
expect_error "-sph_gradient" -sph_gradient linear
expect_error "-sph_h_predict" -sph_h_predict backwards
expect_error "-scene_jitter" -scene_jitter 0.3
expect_error "-scene_seed" -scene_seed -2
# Scene parameters (issue 31): a scene refuses the ones it does not read, and bad states.
expect_error "-scene_contrast: the gresho scene does not take it" -scene gresho -dim 2 -scene_contrast 10
expect_error "-scene_velocity: the ring scene does not take a bulk velocity" -scene ring -dim 2 -scene_velocity 1,0
expect_error "-scene_left: give rho,P,vx" -scene_left 1,1
expect_error "-scene_right: P is" -scene_right 1,-1,0
expect_error "-scene_energy" -scene sedov -scene_energy -1
expect_error "-test_inject_nan" -scene uniform -test_inject_nan 0,1
expect_error "-sph_gradient_isotropy" -sph_gradient corrected -sph_gradient_isotropy 0
expect_error "-sph_gradient corrected with -eos_ambient_pressure" -scene gresho -dim 2 -sph_gradient corrected -eos_ambient_pressure 4
expect_error "-ii_thermal" -scene sound -dim 1 -velocity_separation ii -ii_thermal bogus
expect_error "-ii_lambda_mode" -scene sound -dim 1 -velocity_separation ii -ii_lambda_mode noise
expect_error "-ii_lambda_compression" -scene sound -dim 1 -velocity_separation ii -ii_lambda_compression 1e-3
expect_error "-ii_lambda -1.: must be > 0" -scene sound -dim 1 -velocity_separation ii -ii_lambda -1
expect_error "-ii_on_divergence" -scene sound -dim 1 -velocity_separation ii -ii_on_divergence ignore
expect_error "-options_file" -options_file "$W/does_not_exist.opts"
expect_error "-dim" -dim 4
expect_error "-av_type" -av_type strong
expect_error "-av_directional needs -av_switch compression with -av_type monaghan97" -av_type vnr -av_switch compression -av_directional -scene sod -dim 1 -scene_resolution 64
expect_error "-cfl" -cfl 0
# A real option must be a finite number (PETSc parses nan and inf): every one is checked on reading.
expect_error "-scene_amplitude nan" -scene shear -dim 2 -scene_amplitude nan
expect_error "-scene_amplitude 2.: the density 1 + A sin" -scene sound -dim 1 -scene_amplitude 2
expect_error "-gravity_g: component 1" -scene atmosphere -dim 2 -gravity_g 0,inf
# A value PETSc cannot parse, or none at all (PETSc would ignore it), is named with its option.
expect_error "-cfl abc: not a number" -cfl abc
expect_error "-cfl: missing value" -scene sod -dim 1 -cfl
expect_error "-scene_seed 1.5: not an integer" -scene_seed 1.5
expect_error "-av_directional maybe: not true or false" -av_directional maybe
# PETSc's own options: an unknown type, and a value its parser rejects, named with the option.
expect_error "^sph: error: Unknown TS type: bogus$" -scene sod -dim 1 -ts_type bogus
# PETSc TS types that a plain right-hand side cannot drive (alpha2 crashed in its first step) or that
# are not time-accurate (pseudo): refused before anything is written.
expect_error "^sph: error: -ts_type alpha2: not supported here; one of: kdk kdk_block euler" -scene sod -dim 1 -ts_type alpha2
expect_error "-ts_type pseudo: not supported here" -scene sod -dim 1 -ts_type pseudo
expect_error "-ii_ksp_rtol: Input string abc has no numeric value" -scene sound -dim 1 -velocity_separation ii \
  -ii_ksp_rtol abc
expect_error "unknown option -halo_skinn" -scene sod -dim 1 -halo_skinn 0.1
# A vector option takes one component per axis (or three, the ones beyond the dimension zero).
expect_error "-gravity_centre: 4 components" -scene ring -gravity_centre 0,0,0,1
expect_error "-scene_velocity: component 2 is 1. in a 2-D run" -scene gresho -dim 2 -scene_velocity 0,0,1
# Range checks on the switch and step-control knobs.
expect_error "-av_alpha_initial" -av_switch cullen_dehnen -av_alpha_initial 3
expect_error "-balance_threshold" -balance_threshold 0.5
expect_error "-cfl_force" -cfl_force -1
expect_error "-scene_variant" -scene uniform -scene_variant cylinder
# An output or diagnostics interval the run could not keep to: below its time resolution (the run
# would hang advancing the schedule), or so many files or rows that only a typo explains it (a bound
# on the steps lifts the count).
expect_error "-output_interval 1e-300: below the time resolution" -scene sod -dim 1 -output_interval 1e-300
expect_error "-diagnostics_interval 1e-06: 1e+08 time-series rows up to -ts_max_time 100" -scene sod -dim 1 \
  -ts_max_time 100 -diagnostics_interval 1e-6 -ts_max_steps 20000000
expect_error "-output_interval 1e-05: 1e+07 snapshots" -scene sod -dim 1 -ts_max_time 100 -output_interval 1e-5
# A support-radius bound below what the initial state needs: the run goes on, but says how many particles
# it holds short of their neighbours (Sod 1-D: the 8 of the right state, spacing 1/8, need H = 0.31).
run_capture -scene sod -dim 1 -sph_h_max 0.05 -ts_max_time 0.01
grep -q "^sph: warning: -sph_h_max 0.05 holds 8 of 72 particles of the initial state" "$W/stdout" ||
  { echo "FAIL: no warning for the capped particles"; exit 1; }
expect_error "unknown option -sph_kernal" -sph_kernal m6 -scene sod -dim 1 -scene_resolution 64
# Every option nothing reads is refused before any output, PETSc's as well as ours, and an option of a
# module that is off too (the velocity separation's, read either way); PETSc's own solver options under a
# prefix no solver of the run has get one warning, and the options PETSc reads at the end (-ts_view,
# -options_left, -*_converged_reason) pass.
expect_error "^sph: error: unknown option -ii_lamda (misspelled? see sph -help)$" -scene sod -dim 1 -ii_lamda 1
expect_error "unknown option -ts_max_tme" -scene sod -dim 1 -ts_max_tme 1
expect_error "unknown option -ts_typ" -scene sod -dim 1 -ts_typ rk
expect_error "unknown option -cvode_snes_typo" -scene sod -dim 1 -integrator cvode -cvode_snes_typo 1
run_capture -scene sod -dim 1 -scene_resolution 32 -ts_max_steps 3 -ii_ksp_type cg
grep -q "^sph: warning: no solver of this run reads -ii_ksp_type$" "$W/stdout" ||
  { echo "FAIL: no warning for -ii_ksp_type without the velocity separation"; exit 1; }
run_capture -scene sod -dim 1 -scene_resolution 32 -ts_max_steps 3 -ts_view -options_left -ts_monitor
[ "$rc" -eq 0 ] && ! grep -qi "warning" "$W/stdout" "$W/stderr" || { echo "FAIL: -ts_view / -options_left flagged"; exit 1; }
grep -q "^TS Object: 1 MPI process" "$W/stdout" || { echo "FAIL: -ts_view printed nothing"; exit 1; }
grep -q "There are no unused options" "$W/stdout" || { echo "FAIL: -options_left found unused options"; exit 1; }
# -ts_monitor prints every step, as TSSolve's loop would, for kdk and for PETSc's own types.
[ "$(grep -c "^[0-3] TS dt .* time " "$W/stdout")" -eq 4 ] || { echo "FAIL: -ts_monitor (kdk)"; exit 1; }
run_capture -scene sod -dim 1 -scene_resolution 32 -ts_max_steps 3 -ts_type rk -ts_monitor
[ "$(grep -c "^[0-3] TS dt .* time " "$W/stdout")" -eq 4 ] || { echo "FAIL: -ts_monitor (rk)"; exit 1; }
# -help, -h, --help, -version, --version: print, exit 0 without running (no progress line), write nothing.
for a in -help -h --help -version --version; do
  ( cd "$W" && mkdir -p "cli$a" && cd "cli$a" && "$SPH" "$a" > out.txt 2> err.txt && [ "$(ls | wc -l)" -eq 2 ] &&
    [ -s out.txt ] && [ ! -s err.txt ] && ! grep -q "ETA" out.txt ) || { echo "FAIL: sph $a"; exit 1; }
done
grep -q "^sph .*pair selection" "$W/cli--version/out.txt" && grep -q -- "-sph_kernel" "$W/cli--help/out.txt" ||
  { echo "FAIL: --version / --help output"; exit 1; }
# A resolution whose particles cannot fit the machine's memory: refused while counting, before any
# allocation (the count would otherwise run for ever: 3-D Sod at 1e6 per unit length is ~1e18 particles).
expect_error "-scene_resolution 1000000: the scene has more than" -scene sod -dim 3 -scene_resolution 1000000
# A box whose cell grid cannot hold the kernel support (too coarse for the slab's 0.5 width).
expect_error "cannot hold the kernel support" -scene sod -dim 3 -scene_resolution 4
# A box that holds the initial support but not the converged one (the thin atmosphere column's
# upper rows spread out): stopped at once, naming the bound, rather than retrying to a count.
expect_error "a kernel support outgrew 0.25" -scene atmosphere -dim 2 -scene_resolution 16 \
  -sph_kernel wendland_c4 -sph_eta 1.6
# Too many ranks for the box: the halo does not fit, one line before any step.
set +e
mpiexec --allow-run-as-root --oversubscribe -n 2 "$SPH" -scene sod -dim 1 -scene_resolution 16 -output_dir "$W/np4" > "$W/stdout" 2> "$W/stderr"
rc=$?
set -e
grep "^sph:" "$W/stderr" > "$W/stderr.sph" || true
echo "2 ranks -> exit $rc: $(cat "$W/stderr.sph")"
[ $rc -ne 0 ] && [ "$(grep -c . "$W/stderr.sph")" -eq 1 ] && grep -q "halo" "$W/stderr.sph" && [ ! -e "$W/np4" ] &&
  ! grep -q "PETSC ERROR" "$W/stderr" || { echo "FAIL: halo-does-not-fit error"; cat "$W/stderr"; exit 1; }
# Issue 5, acceptance 7: integrator choices are validated before any step ...
expect_error "-integrator" -integrator euler
expect_error "-arkode_erk_table" -integrator arkode -arkode_erk_table NO_SUCH_TABLE
expect_error "-arkode_dirk_table" -integrator arkode -arkode_method dirk -arkode_dirk_table HEUN_EULER_2_1_2
expect_error "-cvode_method" -integrator cvode -cvode_method euler
expect_error "-arkode_method imex" -scene sod -integrator arkode -arkode_method imex
# Glass relaxation (-relax_fire, FIRE: it steers the leapfrog's velocities, so it needs kdk).
expect_error "-relax_fire: needs" -scene uniform -dim 2 -scene_resolution 8 -relax_fire -integrator arkode
expect_error "-relax_fire: needs" -scene uniform -dim 2 -scene_resolution 8 -relax_fire -ts_type rk
expect_error "-relax_fire_max_step" -relax_fire -relax_fire_max_step 0.5
expect_error "choose one relaxation" -relax_fire -relax_damping 1
expect_error "-relax_damping" -relax_damping -1
expect_error "-sph_regularise_range" -scene shear -sph_regularise zero_mean -sph_regularise_range 3
expect_error "-sph_regularise_strength" -sph_regularise zero_mean -sph_regularise_strength -1
expect_error "-sph_regularise" -sph_regularise springs
expect_error "-sph_regularise shift: needs" -scene shear -sph_regularise shift -ts_type rk
# ... and in-run failures stop with one line and a diagnostic snapshot in the output directory.
in_run_error "-ts_dt_min" -scene sod -dim 1 -scene_resolution 64 -ts_dt_min 0.01
in_run_error "-ts_dt_min" -scene sod -dim 1 -scene_resolution 64 -ts_type rk -ts_dt_min 0.01
# u < 0: DISPH's Sedov blast without the energy criterion at CFL 0.5 (step 2). The Noh implosion with
# DISPH that this case used stopped only through the viscosity's negative grad-h factors, now clamped.
in_run_error "reached u = .*(<= 0)" -scene sedov -scene_resolution 16 -sph_formulation disph -cfl_energy 0 -cfl 0.5
# Without -ts_dt_min a collapsing adaptive step stops too (CVODE on the sound wave with PETSc's own SNES
# test alone used to shrink dt to 1e-19 and run for ever): an explicit adaptive method asked for a
# tolerance below round-off rejects every step, whatever the initial state (the CVODE case collapses or
# gives up at t = 0 depending on the round-off of its first steps: R = 32 and 48 collapsed, 64 gave up,
# and a jittered R = 32 gave up).
in_run_error "the adaptive time step collapsed" -scene sod -dim 1 -scene_resolution 64 -ts_type rk \
  -ts_adapt_type basic -ts_rtol 1e-30 -ts_atol 1e-30 -ts_max_reject 100
# A step the integrator cannot take: CVODE on the sound wave with PETSc's SNES test alone, at its default
# resolution, gives up at the first step.
in_run_error "CVODE BDF + SNES (cvode_) step failed" -options_file "$ROOT/options/sound1d.opts" \
  -integrator cvode -cvode_snes_convergence_test default
# An explicit bound that cannot advance the run stops it without -ts_dt_min too: an unsoftened point
# mass at the centre of the Sod tube, which a particle reaches (the step used to fall to 0 and the run
# to spin for ever at t = 0.0022).
in_run_error "the time step fell to .* constraint: gravity), below 1e-10 of the largest" -scene sod -dim 1 \
  -scene_resolution 32 -gravity point
# A state that is no longer finite (here a bulk velocity of 1.7e308 drifts the particles to inf) is
# caught before its cells are binned, naming the particle.
in_run_error "particle id .* has a non-finite position or velocity" -scene uniform -dim 1 -scene_resolution 16 \
  -scene_velocity 1.7e308 -ts_fixed_dt 10 -ts_max_time 20
# Issue 6, acceptance 8: a velocity-separation solve that does not converge stops the run with one line
# naming the solver and its reason (diagnostic snapshot and solver record kept): the set-up solve (KSP),
# and level 1's Newton solve in the first step; -ii_on_divergence continue counts it and goes on.
G=(-scene gresho -scene_resolution 32 -velocity_separation ii -ts_max_steps 3)
in_run_error "velocity-separation solve did not converge at t = 0 (after 0 steps): KSP DIVERGED_ITS" "${G[@]}" \
  -ii_ksp_max_it 3
in_run_error "velocity-separation solve did not converge at t = 0 (after 0 steps): SNES DIVERGED_MAX_IT" \
  "${G[@]}" -ii_level 1 -ii_snes_max_it 1
[ -s "$out/snapshot_0000.h5" ] && [ "$(tail -n 1 "$out/ii_solver.csv" | awk -F, '{print $NF}')" -lt 0 ] ||
  { echo "FAIL: the failed Newton solve: initial snapshot and its record"; exit 1; }
run_capture "${G[@]}" -ii_level 1 -ii_snes_max_it 1 -ii_on_divergence continue
[ "$rc" -eq 0 ] && grep -q "warning: the velocity-separation solve did not converge.*going on" "$W/stdout" ||
  { echo "FAIL: -ii_on_divergence continue"; exit 1; }
$CHECK value "$out/summary.json" velocity_separation.failures '==' 3
# -version names our version and the linked libraries, and runs nothing (no output directory).
(cd "$W" && "$SPH" -version > "$W/version.out" 2>&1) || { echo "FAIL: -version exit"; exit 1; }
grep -q "^sph .*petsc 3\..*sundials .*hdf5 .*mpi " "$W/version.out" && [ ! -e "$W/output" ] ||
  { echo "FAIL: -version"; cat "$W/version.out"; exit 1; }
echo "all bad-input cases rejected cleanly"
