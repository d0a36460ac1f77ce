#!/usr/bin/env bash
# The README's five-minute tutorial runs as written: its commands (the sh block under the "tutorial"
# marker) are run in a scratch tree whose scripts/, options/ and build/ are this checkout's, the
# velocity-separation study at its smallest size (--quick -> --smoke: the tutorial's study takes two
# minutes, its table at N = 16^2 seconds). Then: the plot and summaries exist, Sod 3-D at R = 32 is
# within the peers' range at R = 64 (L1_density <= 0.028; measured 0.02631, deterministic), and the
# 1- and 2-rank runs agree to 1e-10 (measured: velocity 1.7e-12 relative, positions 2e-14).
source "$(dirname "$0")/common.sh"
T="$W/tree"
mkdir -p "$T"
ln -s "$ROOT/scripts" "$T/scripts"
ln -s "$ROOT/options" "$T/options"
ln -s "$(dirname "$SPH")" "$T/build"
/usr/bin/python3 - "$ROOT/README.md" > "$W/tutorial.sh" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
m = re.search(r"<!-- tutorial:[^>]*-->\s*```sh\n(.*?)```", text, re.S)
assert m, "README.md has no tutorial block"
print(m.group(1).replace("--quick", "--smoke"), end="")
PY
[ "$(grep -c . "$W/tutorial.sh")" -ge 4 ] || { echo "FAIL: the tutorial block has too few commands"; exit 1; }
cat "$W/tutorial.sh"
( cd "$T" && bash -euo pipefail "$W/tutorial.sh" ) > "$W/tutorial.log" 2>&1 || { cat "$W/tutorial.log"; echo "FAIL: the tutorial"; exit 1; }
grep -E "Coordinates|Velocities|InternalEnergy" "$W/tutorial.log"
for f in output/sod3d/profiles.png output/sod3d_disph/profiles.png output/sod3d/summary.json \
         output/sod3d_2ranks/summary.json output/ii_quick/ii_convergence.md; do
  [ -s "$T/$f" ] || { echo "FAIL: the tutorial did not write $f"; exit 1; }
done
$CHECK value "$T/output/sod3d" errors.L1_density '<=' 0.028
$CHECK same "$T/output/sod3d/snapshot_0001.h5" "$T/output/sod3d_2ranks/snapshot_0001.h5" 1e-10
echo "readme tutorial: OK"
