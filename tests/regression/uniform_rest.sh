#!/usr/bin/env bash
# Issue 2, acceptance 7: a periodic lattice at rest stays at rest: max |v| < 1e-10 c after 100
# steps, in 1-D, 2-D and 3-D; also between reflecting (mirror-ghost) walls and between layers of
# fixed boundary particles.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   max |v|/c 0 to 2.5e-12 in every dimension and boundary (< 1e-10). A lattice at rest is the claim; a
#   jittered one moves (1.4e-6 to 2.0e-6).
source "$(dirname "$0")/common.sh"
for d in 1 2 3; do
  R=$([ $d = 1 ] && echo 128 || ([ $d = 2 ] && echo 48 || echo 24))
  quiet "$SPH" -scene uniform -dim $d -scene_resolution $R -ts_max_steps 100 -ts_max_time 100 -output_dir "$W/u$d"
  $CHECK value "$W/u$d" steps '>=' 100
  $CHECK value "$W/u$d" errors.max_speed_over_c '<' 1e-10
  for v in mirror fixed; do
    quiet "$SPH" -scene uniform -scene_variant $v -dim $d -scene_resolution $R -ts_max_steps 100 -ts_max_time 100 \
      -output_dir "$W/u$d$v"
    $CHECK value "$W/u$d$v" errors.max_speed_over_c '<' 1e-10
  done
done
