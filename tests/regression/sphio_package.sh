#!/usr/bin/env bash
# Issue 29, acceptances 4 and 5: the Python reader installs offline from the checkout and reads a run
# with its units; `cmake --install` gives a working sph with the reader, the options files, the
# documentation and the man page beside it.
# 4. `pip install --no-deps --no-build-isolation` of python/ into a venv that sees Debian's packages
#    (PIP_NO_INDEX: no network), then, with PYTHONPATH unset, `import sphio` is the installed copy, its
#    version sph's, and it reads a Sod 3-D run made with -units astro: the snapshots' times as
#    summary.json's end time, Density in cgs = the code's numbers x M/L^3 of the file's /Units (1e-15),
#    the unyt quantity in g/cm**3, the time series' last energy = summary.json's final energy.
# 5. `cmake --install BUILD --prefix DIR`: DIR/bin/sph -help exits 0 listing the options, -version names
#    the build's version, the installed options file runs a scene, the installed sphio reads it.
# Spread: none (file contents and exit codes).
source "$(dirname "$0")/common.sh"
BUILD=${1:?usage: sphio_package.sh BUILD_DIR}
version=$("$SPH" -version 2>&1 | sed -n 's/^sph \([0-9.]*\) .*/\1/p')
[ -n "$version" ] || { echo "FAIL: sph -version names no version"; exit 1; }

cp -r "$ROOT/python" "$W/src" # an in-tree build writes build/ and *.egg-info: not into the checkout
/usr/bin/python3 -m venv --system-site-packages "$W/venv"
PIP_NO_INDEX=1 PIP_DISABLE_PIP_VERSION_CHECK=1 quiet "$W/venv/bin/pip" install --no-deps --no-build-isolation "$W/src"
quiet "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 16 -ts_max_steps 6 -output_interval 0.02 \
  -units astro -output_dir "$W/run"
env -u PYTHONPATH "$W/venv/bin/python" - "$W" "$version" <<'PY'
import sys, numpy as np, sphio
w, version = sys.argv[1], sys.argv[2]
assert sphio.__file__.startswith(w + "/venv/"), sphio.__file__
assert sphio.__version__ == version, (sphio.__version__, version)
run = sphio.Run(w + "/run")
summ = run.summary
assert len(run) >= 2, len(run)
assert abs(run.times[-1] - summ["time"]) <= 1e-12 * summ["time"], (run.times, summ["time"])
s = run[-1]
u = s.units
f = u.mass / u.length ** 3
assert abs(s.factor("Density") / f - 1) < 1e-15, (s.factor("Density"), f)
assert np.array_equal(s.cgs("Density"), s.rho * s.factor("Density"))
q = s.quantity("Density")
assert str(q.units) == "g/cm**3", q.units
assert abs(float(q[0].to("kg/m**3").v) / (s.rho[0] * f * 1e3) - 1) < 1e-14
assert s.exponents("InternalEnergy") == {"cm": 2, "s": -2}, s.exponents("InternalEnergy")
e = run.timeseries["energy"][-1]
assert abs(e / summ["conservation"]["energy_final"] - 1) < 1e-10, (e, summ["conservation"])
print("sphio %s from %s: %d snapshots to t = %g, Density in cgs with factor %.6e = M/L^3 of /Units, "
      "unyt %s, time series energy = summary's" % (sphio.__version__, sphio.__file__, len(run), run.times[-1],
                                                     s.factor("Density"), q.units))
PY

quiet cmake --install "$BUILD" --prefix "$W/inst"
"$W/inst/bin/sph" -help > "$W/help.txt" 2>&1 || { echo "FAIL: installed sph -help exits non-zero"; exit 1; }
grep -q -- "-sph_formulation" "$W/help.txt" || { echo "FAIL: installed sph -help lists no options"; exit 1; }
"$W/inst/bin/sph" -version 2>&1 | grep -q "^sph $version " || { echo "FAIL: installed sph -version"; exit 1; }
for f in share/sph/options/sod3d.opts share/man/man1/sph.1 share/doc/sph/README.md share/doc/sph/options.md; do
  [ -s "$W/inst/$f" ] || { echo "FAIL: cmake --install did not install $f"; exit 1; }
done
quiet "$W/inst/bin/sph" -options_file "$W/inst/share/sph/options/sod3d.opts" -scene_resolution 16 -ts_max_steps 2 \
  -output_dir "$W/irun"
site=$(ls -d "$W"/inst/lib/python3*/dist-packages)
PYTHONPATH=$site /usr/bin/python3 -c "
import sys, sphio
assert sphio.__file__.startswith('$site'), sphio.__file__
s = sphio.Run('$W/irun')[-1]
assert s.n == sphio.Run('$W/irun').summary['n_particles'] and s.rho.min() > 0
print('cmake --install: sph -help and -version work, %s ran from the installed options file (%d particles), '
      'read by the installed sphio' % (s.scene, s.n))
"
