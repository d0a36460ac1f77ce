"""The extremes suite's table: valid input pushed to its limits, each case with the outcome it must have.

A case's expected outcome is one of
  correct  runs to the end and meets its checks (a physics metric within a stated bound, conservation
           to a stated tolerance);
  stopped  stops cleanly: one line naming the cause (matched by `cause`), non-zero exit, nothing
           half-written;
  limit    runs to the end but misses a check: a limit of the method, stated in `limit` with the
           measured threshold (docs/extremes.md lists them). Nothing else may exit 0 with a wrong answer.
Several may be allowed ("correct|stopped") where either is an honest answer and the table says which
happened. `quick` cases form `scripts/extremes --quick`, which the test suite runs.
Bounds sit where the physics claim is; the measured values are in docs/extremes.md, not here.
"""
import math
import os

from .checks import Check as C

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def opts(name):
    return ["-options_file", os.path.join(ROOT, "options", name + ".opts")]


class Case:
    def __init__(self, name, group, args, expect, checks=(), cause=None, limit=None, ranks=1, wall=120,
                 quick=False, probes=(), note="", prepare=None, show=()):
        self.name, self.group, self.args, self.expect = name, group, list(args), expect
        self.show = list(show)  # metrics the table shows besides the checked ones
        self.checks, self.cause, self.limit, self.ranks, self.wall = list(checks), cause, limit, ranks, wall
        self.quick, self.probes, self.note, self.prepare = quick, list(probes), note, prepare

    def refs(self):
        r = [c.refs()[0] for c in self.checks if c.refs()]
        return r + [p[1] for p in self.probes if p[0] == "compare"]

    def settings(self):
        out, skip = [], False
        for a in self.args:
            if skip:
                skip = False
                continue
            if a == "-options_file":
                skip = True
                out.append(os.path.basename(self.args[self.args.index(a) + 1]).replace(".opts", ""))
                continue
            out.append(a)
        return " ".join(out)


ENERGY = "conservation.energy_rel_drift"


COLLIDE_3D = opts("sod3d") + ["-scene_resolution", "64", "-scene_left", "1,6e-5,1", "-scene_right", "1,6e-5,-1",
                              "-ts_max_time", "0.3"]
LATTICE_SHOCK = ("a lattice compressed 4:1 along x behind a strong shock is resolved by fewer neighbours along x: "
                 "the post-shock density falls short of 4 (3.5 at R = 32) and the shocks run ahead; 1-D is exact, "
                 "jitter and more neighbours halve it")
MASS_RATIO = ("a mass ratio 1e4 across the contact: the light particles' densities are smoothed over their heavy "
              "neighbours and the shock runs ahead (it converges slowly with resolution)")


def strong_shocks():
    cases = [
        Case("sedov3d_E1e6", "strong shocks",
             opts("sedov") + ["-scene_resolution", "32", "-scene_energy", "1e6", "-scene_pressure", "1e-12",
                              "-ts_max_time", "5e-5"],
             "correct", [C("errors.shock_radius_rel_error", "<=", 0.05), C(ENERGY, "<=", 5e-3)], quick=True,
             note="Mach ~1e5 (E/P = 1e18); R_s exact 0.347 at t = 5e-5"),
        Case("sedov2d_E1", "strong shocks",
             opts("sedov") + ["-dim", "2", "-scene_resolution", "128", "-ts_max_time", "0.05"],
             "correct", [C(ENERGY, "<=", 5e-3)], note="reference of sedov2d_E1e6 (self-similar: R_s(E, t) = R_s(1, t sqrt(E)))"),
        Case("sedov2d_E1e6", "strong shocks",
             opts("sedov") + ["-dim", "2", "-scene_resolution", "128", "-scene_energy", "1e6", "-scene_pressure",
                              "1e-12", "-ts_max_time", "5e-5"],
             "correct", [C("errors.shock_radius", "<=", ("rel", "sedov2d_E1", 0.05)), C(ENERGY, "<=", 5e-3)]),
        Case("noh3d", "strong shocks", opts("noh") + ["-dim", "3", "-scene_resolution", "24"],
             "correct|limit", [C("errors.shock_radius_rel_error", "<=", 0.05), C(ENERGY, "<=", 1e-3)], wall=900,
             limit="under-resolved 3-D Noh: the plateau is under-compressed and the shock runs ahead (wall "
                   "heating; SPH's known Noh defect)"),
        Case("sod_p1e6_rho100_1d", "strong shocks",
             opts("sod1d") + ["-scene_resolution", "3200", "-scene_right", "0.01,1e-6,0", "-ts_max_time", "0.1"],
             "correct", [C("errors.shock_travel_rel_error", "<=", 0.05), C(ENERGY, "<=", 1e-3)],
             quick=True, note="pressure ratio 1e6, density ratio 100, equal masses"),
        Case("sod_p1e6_rho1e4_mass1d", "strong shocks",
             opts("sod1d") + ["-scene_variant", "mass", "-scene_right", "1e-4,1e-6,0", "-ts_max_time", "0.1"],
             "correct|limit", [C("errors.shock_travel_rel_error", "<=", 0.05), C(ENERGY, "<=", 1e-3)], quick=True,
             limit=MASS_RATIO, note="density ratio 1e4 by a mass ratio 1e4 on one lattice"),
        Case("sod_p1e6_rho1e4_mass1d_R1600", "strong shocks",
             opts("sod1d") + ["-scene_variant", "mass", "-scene_right", "1e-4,1e-6,0", "-ts_max_time", "0.1",
                              "-scene_resolution", "1600"],
             "correct|limit", [C("errors.shock_travel_rel_error", "<=", 0.05), C(ENERGY, "<=", 1e-3)],
             limit=MASS_RATIO, note="the same at 4x the resolution"),
        Case("sod_p1e6_rho1e4_3d", "strong shocks",
             opts("sod3d") + ["-scene_right", "1e-4,1e-6,0", "-ts_max_time", "0.1"],
             "stopped", cause=r"cannot hold the kernel support",
             note="equal masses: the right lattice is 21.5x coarser, one site across the tube"),
        Case("collide_m100_1d", "strong shocks",
             opts("sod1d") + ["-scene_left", "1,6e-5,1", "-scene_right", "1,6e-5,-1", "-ts_max_time", "0.3"],
             "correct", [C("errors.shock_travel_rel_error", "<=", 0.05), C(ENERGY, "<=", 1e-3)], quick=True,
             note="two streams at +-1, c = 0.01: Mach 100 each"),
        Case("collide_m100_3d", "strong shocks", COLLIDE_3D, "correct|limit",
             [C("errors.shock_travel_rel_error", "<=", 0.05), C(ENERGY, "<=", 1e-3)], wall=400, limit=LATTICE_SHOCK),
        Case("collide_m100_3d_jitter", "strong shocks", COLLIDE_3D + ["-scene_jitter", "0.1"], "correct|limit",
             [C("errors.shock_travel_rel_error", "<=", 0.05), C(ENERGY, "<=", 1e-3)], wall=400, limit=LATTICE_SHOCK,
             note="the same lattice jittered by 0.1 spacings"),
        Case("collide_m100_3d_c4", "strong shocks", COLLIDE_3D + ["-sph_kernel", "wendland_c4", "-sph_eta", "1.6"],
             "correct|limit", [C("errors.shock_travel_rel_error", "<=", 0.05), C(ENERGY, "<=", 1e-3)], wall=600,
             limit=LATTICE_SHOCK, note="Wendland C4 at eta 1.6 (about 100 neighbours)"),
    ]
    return cases


CONTACT_BLIP = ("SSPH's spurious pressure blip at a contact of unequal masses grows with the contrast (the "
                "surface-tension defect DISPH removes)")


def cold_gas():
    cases = []
    for f in ("ssph", "disph"):
        cases.append(Case("cold_flow_%s" % f, "cold gas",
                          ["-scene", "uniform", "-dim", "2", "-scene_resolution", "32", "-scene_pressure", "1e-12",
                           "-scene_velocity", "1,0.5", "-scene_jitter", "0.05", "-sph_formulation", f,
                           "-ts_max_time", "2"],
                          "correct|stopped", [C("conservation.momentum_abs_drift", "<=", 1e-12),
                                              C("errors.max_speed_over_c", "<=", 1.0)], quick=f == "disph",
                          note="u = 1.5e-12, Mach 1e6 bulk flow, jittered lattice: speeds relative to the flow stay subsonic"))
        cases.append(Case("cold_stream_%s" % f, "cold gas",
                          ["-scene", "contact", "-scene_variant", "mass", "-scene_contrast", "1000",
                           "-scene_velocity", "3,0", "-scene_resolution", "64", "-sph_formulation", f,
                           "-ts_max_time", "1"],
                          "correct|limit", [C("errors.mean_dP_over_P", "<=", 0.05), C(ENERGY, "<=", 1e-3)],
                          limit=CONTACT_BLIP,
                          note="stripe 1000x denser and colder (u 1000x lower) moving at Mach 1.5 of the hot gas"))
    for f in ("ssph", "disph"):
        cases.append(Case("noh2d_%s" % f, "cold gas", opts("noh") + ["-sph_formulation", f], "correct|limit",
                          [C("errors.shock_radius_rel_error", "<=", 0.05), C(ENERGY, "<=", 1e-3)],
                          limit="the 2-D Noh shock runs ahead (wall heating; SPH's known Noh defect)",
                          note="cold (P = 1e-6) gas converging at Mach ~1e3"))
        cases.append(Case("sedov3d_%s" % f, "cold gas", opts("sedov") + ["-scene_resolution", "32", "-sph_formulation", f],
                          "correct|stopped", [C("errors.shock_radius_rel_error", "<=", 0.05), C(ENERGY, "<=", 5e-3)],
                          cause=r"reached u = .*\(<= 0\)", quick=f == "disph",
                          note="u of the blast 1e6 times the background's"))
    return cases


def contrasts():
    cases = []
    for ratio in (10, 100, 1000):
        for f in ("ssph", "disph"):
            cases.append(Case("contact_%d_%s" % (ratio, f), "contrasts",
                              ["-scene", "contact", "-scene_variant", "mass", "-scene_contrast", str(ratio),
                               "-scene_resolution", "64", "-sph_formulation", f, "-ts_max_time", "1"],
                              "correct|limit", [C("errors.mean_dP_over_P", "<=", 0.01), C(ENERGY, "<=", 1e-3)],
                              quick=ratio == 100,
                              limit=CONTACT_BLIP))
    for f in ("ssph", "disph"):
        cases.append(Case("square_100_%s" % f, "contrasts",
                          opts("square") + ["-scene_contrast", "100", "-scene_resolution", "64", "-sph_formulation", f,
                                            "-ts_max_time", "1"],
                          "correct|limit", [C("errors.heavy_inside_fraction", ">=", 0.99),
                                            C("errors.mean_dP_over_P", "<=", 0.01)],
                          limit="SSPH's square dissolves at contrast 100"))
    return cases


def neighbours():
    cases = [
        Case("pairing_m4_500", "neighbours and kernels",
             ["-scene", "uniform", "-dim", "3", "-scene_resolution", "16", "-sph_kernel", "m4", "-sph_eta", "2.697",
              "-scene_jitter", "0.05", "-ts_max_time", "3"],
             "correct", [C("pairs.fraction_closer_than_0.1H", ">=", 0.05)], probes=[("pairs",)], quick=True,
             note="500 neighbours: M4 must pair (the pairing instability)"),
        Case("pairing_c6_500", "neighbours and kernels",
             ["-scene", "uniform", "-dim", "3", "-scene_resolution", "16", "-sph_kernel", "wendland_c6",
              "-sph_eta", "2.010", "-scene_jitter", "0.05", "-ts_max_time", "3"],
             "correct", [C("pairs.fraction_closer_than_0.1H", "<=", 1e-3)], probes=[("pairs",)], quick=True,
             note="500 neighbours: Wendland C6 must not pair (Dehnen & Aly 2012)"),
    ]
    for k in ("m4", "m6", "wendland_c2", "wendland_c4", "wendland_c6"):
        for eta in (0.8, 0.9, 1.0, 1.2348, 1.6, 2.0, 2.5, 3.0):
            cases.append(Case("eta_%s_%g" % (k, eta), "eta scan",
                              ["-scene", "uniform", "-dim", "2", "-scene_resolution", "32", "-sph_kernel", k,
                               "-sph_eta", str(eta), "-scene_jitter", "0.05", "-ts_max_time", "3"],
                              "correct|limit|stopped",
                              [C("pairs.fraction_closer_than_0.1H", "<=", 0.01), C("errors.max_speed_over_c", "<=", 0.3)],
                              probes=[("pairs",)], wall=180, quick=(k, eta) in (("m4", 1.6), ("wendland_c4", 1.6)),
                              limit="below its smallest stable eta (or above, for the pairing kernels) a kernel's "
                                    "jittered lattice does not settle"))
    return cases


def time_step():
    cases = []
    steppers = {"kdk": [], "rk4": ["-ts_type", "rk", "-ts_rk_type", "4"],
                "arkode": ["-integrator", "arkode", "-arkode_fixed_step", "true"]}
    for name, extra in steppers.items():
        for cfl in (0.01, 0.03, 0.1, 0.3, 0.6, 1.0):
            cases.append(Case("cfl_%s_%g" % (name, cfl), "time step",
                              opts("sod1d") + extra + ["-cfl", str(cfl)],
                              "correct|limit|stopped",
                              [C("errors.L1_density", "<=", ("ref", "cfl_kdk_0.01", 1.25)), C(ENERGY, "<=", 1e-2)],
                              cause=r"u = |time step|non-finite", quick=(name, cfl) in (("kdk", 0.01), ("kdk", 1.0), ("rk4", 1.0)),
                              limit="above its largest stable CFL an integrator's Sod is wrong or stops"))
    return cases


def ic_elongated(out):
    """A 2-D periodic box 1000 x 1 holding a lattice at rest at spacing 1/4 (16,000 particles)."""
    import numpy as np
    from sphio.ic import write_ic
    path = os.path.join(out, "ic_elongated.h5")
    n = (4000, 4)
    i, j = np.meshgrid(np.arange(n[0]), np.arange(n[1]), indexing="ij")
    x = np.stack([(i.ravel() + 0.5) * 0.25, (j.ravel() + 0.5) * 0.25, np.zeros(i.size)], axis=1)
    N = x.shape[0]
    write_ic(path, x, np.full(N, 0.0625), np.full(N, 1.5), np.full(N, 1.2348 * 0.25), [1000.0, 1.0, 1.0], 2)
    return ["-ic", path]


def memory_args(out):
    """A 3-D uniform lattice with twice as many particles as the machine's memory holds at 2 kB each."""
    mem = 0
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemTotal:"):
                mem = int(line.split()[1]) * 1024
    R = int(math.ceil((2.0 * mem / 2000.0) ** (1.0 / 3.0)))
    return ["-scene_resolution", str(R)]


def sizes():
    uni1 = ["-scene", "uniform", "-dim", "1"]
    return [
        Case("n1", "resolution and size", uni1 + ["-scene_resolution", "1"], "stopped",
             cause=r"cannot hold the kernel support", quick=True),
        Case("n2", "resolution and size", uni1 + ["-scene_resolution", "2"], "stopped",
             cause=r"cannot hold the kernel support"),
        Case("n10", "resolution and size", uni1 + ["-scene_resolution", "10", "-ts_max_time", "1"], "correct",
             [C("errors.max_speed_over_c", "<=", 1e-12), C("errors.max_density_error", "<=", 1e-2)], quick=True),
        Case("one_cell", "resolution and size",
             ["-scene", "uniform", "-dim", "3", "-scene_resolution", "10", "-sph_cell_factor", "4", "-ts_max_time", "1"],
             "correct", [C("errors.max_speed_over_c", "<=", 1e-12), C("errors.max_density_error", "<=", 1e-2)],
             note="1000 particles, cell edge 4 support radii: the whole box is one cell"),
        Case("elongated_1000", "resolution and size",
             ["-scene", "file", "-ts_max_time", "2", "-eos_gamma", "1.6666666666666667"], "correct",
             [C("conservation.momentum_abs_drift", "<=", 1e-12), C(ENERGY, "<=", 1e-12)],
             prepare=ic_elongated, quick=True, note="2-D periodic box 1000 x 1, 16,000 particles at rest"),
        Case("elongated_1000_2ranks", "resolution and size",
             ["-scene", "file", "-ts_max_time", "2", "-eos_gamma", "1.6666666666666667"], "correct",
             [C("ranks.max_rel_difference", "<=", 1e-10)], ranks=2, prepare=ic_elongated, quick=True,
             probes=[("compare", "elongated_1000")]),
        Case("ranks4_n50", "resolution and size", uni1 + ["-scene_resolution", "50", "-scene_jitter", "0.1",
                                                          "-ts_max_time", "1"],
             "correct", [C("conservation.momentum_abs_drift", "<=", 1e-12)], quick=True,
             note="reference of ranks4_n50_4ranks"),
        Case("ranks4_n50_4ranks", "resolution and size", uni1 + ["-scene_resolution", "50", "-scene_jitter", "0.1",
                                                                 "-ts_max_time", "1"],
             "correct", [C("ranks.max_rel_difference", "<=", 1e-10)], ranks=4, quick=True,
             probes=[("compare", "ranks4_n50")], note="50 particles on 4 ranks (subdomains without particles)"),
        Case("memory", "resolution and size", ["-scene", "uniform", "-dim", "3"], "stopped",
             cause=r"exceed the .* GB of memory", prepare=memory_args, quick=True,
             note="twice the particles this machine's memory holds"),
    ]


def galilean():
    """The square and Gresho moved at ten outer sound speeds (diagonally) against the same realisation
    at rest: both jittered (seed 1), as a lattice at rest keeps a symmetry that round-off in the moving
    copy breaks."""
    cases = []
    for name, base, mach_v, metrics in (
            ("square", opts("square") + ["-scene_resolution", "64", "-ts_max_time", "1"], "14.43,14.43",
             ["errors.mean_dP_over_P", "errors.heavy_inside_fraction"]),
            ("gresho", opts("gresho") + ["-scene_resolution", "64", "-ts_max_time", "1"], "21.98,21.98",
             ["errors.L1_vphi_binned"])):
        base = base + ["-scene_jitter", "0.02"]
        cases.append(Case("%s_rest" % name, "galilean invariance", base, "correct", [C(ENERGY, "<=", 1e-2)],
                          quick=name == "square", note="reference of %s_mach10" % name))
        cases.append(Case("%s_mach10" % name, "galilean invariance", base + ["-scene_velocity", mach_v], "correct",
                          [C(m, "<=", ("rel", "%s_rest" % name, 0.10)) for m in metrics], quick=name == "square",
                          note="bulk velocity 10 sound speeds of the outer gas, diagonal"))
    return cases


def long_runs():
    """1e5 steps: the energy drift per step and the noise a lattice at rest or a sound wave carries at the
    end. Inviscid kdk runs at CFL 0.1 grow a weak instability from round-off (docs/extremes.md)."""
    steps = ["-ts_max_steps", "100000", "-ts_max_time", "1e9"]
    lattice = ["-scene", "uniform", "-dim", "2", "-scene_resolution", "16"] + steps
    sound = opts("sound1d") + ["-scene_resolution", "32"] + steps
    kdk_limit = "inviscid kdk at CFL >= 0.08: a weak exponential instability grows from round-off over ~1e4 steps"
    lattice_limit = ("a square lattice at rest without viscosity is not a stable equilibrium: round-off grows "
                     "into motion at the speed of sound over 1e5 steps, with every integrator")
    lat_checks = [C("errors.max_speed_over_c", "<=", 1e-10), C("series.energy_drift_per_step", "<=", 1e-15)]
    snd_checks = [C("series.energy_drift_per_step", "<=", 1e-14), C("wave.noise_over_amplitude", "<=", 0.05)]
    return [
        Case("lattice_1e5_m4", "long runs", lattice, "correct|limit", lat_checks, probes=[("timeseries",)],
             wall=300, limit=lattice_limit),
        Case("lattice_1e5_m4_cfl0.05", "long runs", lattice + ["-cfl", "0.05"], "correct|limit", lat_checks,
             probes=[("timeseries",)], wall=300, limit=lattice_limit),
        Case("lattice_1e5_m4_rk4", "long runs", lattice + ["-ts_type", "rk", "-ts_rk_type", "4"], "correct|limit",
             lat_checks, probes=[("timeseries",)], wall=600, limit=lattice_limit),
        Case("lattice_1e5_c4", "long runs", lattice + ["-sph_kernel", "wendland_c4", "-sph_eta", "1.6"],
             "correct|limit", lat_checks, probes=[("timeseries",)], wall=300, limit=lattice_limit),
        Case("lattice_1e5_c4_rk4", "long runs", lattice + ["-sph_kernel", "wendland_c4", "-sph_eta", "1.6", "-ts_type",
                                                           "rk", "-ts_rk_type", "4"],
             "correct|limit", lat_checks, probes=[("timeseries",)], wall=600, limit=lattice_limit),
        Case("sound_1e5_kdk", "long runs", sound, "correct|limit", snd_checks, probes=[("timeseries",), ("sine",)],
             wall=300, limit=kdk_limit),
        Case("sound_1e5_kdk_cfl0.05", "long runs", sound + ["-cfl", "0.05"], "correct|limit", snd_checks,
             probes=[("timeseries",), ("sine",)], wall=300, limit=kdk_limit),
        Case("sound_1e5_rk4", "long runs", sound + ["-ts_type", "rk", "-ts_rk_type", "4"], "correct", snd_checks,
             probes=[("timeseries",), ("sine",)], wall=600),
    ]


II_SHOW = ["velocity_separation.krylov_per_solve", "velocity_separation.newton_per_solve",
           "velocity_separation.residual_relative_max"]


def implicit():
    cases = []
    base = opts("shear") + ["-scene_resolution", "32", "-velocity_separation", "ii", "-ts_max_time", "0.5"]
    for lam in ("1e-6", "1e-4", "1e-2", "1", "10"):
        cases.append(Case("ii_lambda_%s" % lam, "implicit scheme", base + ["-ii_lambda", lam], "correct|stopped",
                          [C("velocity_separation.failures", "<=", 0), C(ENERGY, "<=", 1e-2)],
                          cause=r"velocity separation|solve|KSP|SNES", quick=lam == "1e-6", show=II_SHOW))
    for cfl in ("0.3", "1"):
        cases.append(Case("ii_level1_cfl%s" % cfl, "implicit scheme",
                          base + ["-ii_level", "1", "-cfl", cfl], "correct|stopped",
                          [C("velocity_separation.failures", "<=", 0), C(ENERGY, "<=", 1e-2)],
                          cause=r"velocity separation|solve|KSP|SNES", show=II_SHOW))
    # Solvers starved of iterations: the solve fails, and the run stops naming the solver's reason.
    starved = r"velocity-separation solve did not converge at t = .*(KSP|SNES) DIVERGED"
    cases.append(Case("ii_level0_ksp_starved", "implicit scheme", base + ["-ii_ksp_max_it", "1", "-ii_ksp_rtol", "1e-14"],
                      "stopped", cause=starved, quick=True))
    cases.append(Case("ii_level1_snes_starved", "implicit scheme",
                      base + ["-ii_level", "1", "-ii_snes_max_it", "1", "-ii_snes_rtol", "1e-14"], "stopped",
                      cause=starved))
    return cases


def bad_numbers():
    base = ["-scene", "uniform", "-dim", "2", "-scene_resolution", "16", "-test_inject_nan", "5,37"]
    cause = r"particle id 37 reached u = nan.*\(step 5\)"
    return [Case("nan_step5", "bad numbers mid-run", base, "stopped", cause=cause, quick=True),
            Case("nan_step5_2ranks", "bad numbers mid-run", base, "stopped", cause=cause, ranks=2, quick=True)]


def all_cases():
    cases = strong_shocks() + cold_gas() + contrasts() + neighbours() + time_step() + sizes() + galilean() + \
        long_runs() + implicit() + bad_numbers()
    names = [c.name for c in cases]
    assert len(names) == len(set(names)), "duplicate case names"
    return cases
