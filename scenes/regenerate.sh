#!/usr/bin/env bash
# Regenerates every table and chart that docs/ and README.md quote, and stamps the
# machine, the commit and the date into scenes/regenerated.md (with each step's time).
#
#   bash scenes/regenerate.sh            # everything (each step's time goes into the stamp)
#   bash scenes/regenerate.sh glints     # one step: perf, latency, latency-wgsl, cost, glints, glint-stability, specular,
#                                        # stability, reference, normal-map-filters, deferred, deferred-stability, crosscheck,
#                                        # crosscheck-deferred, crosscheck-wgsl, crosscheck-foreign, wgsl-speed
#
# Timings are only comparable within one run: check the load (the stamp records the
# load average before and after each step) and rerun on an idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."

steps=("$@")
[ ${#steps[@]} -eq 0 ] && steps=(perf latency latency-wgsl cost glints zk16-cells glint-normal-map glint-stability specular stability reference normal-map-filters deferred deferred-stability crosscheck crosscheck-deferred crosscheck-wgsl crosscheck-foreign wgsl-speed)

cargo build --release --bin quadraster
cargo build --release -p quadraster-lab --example cost_curves --example glint_table \
  --example reference_truth --example normal_map_filters
cargo build --release -p crosscheck
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-runtime-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR"
q=target/release/quadraster

stamp=scenes/regenerated.md
tmp="$stamp.tmp.$$"
rows="$tmp.rows"
commit="$(git rev-parse --short HEAD)$(git diff --quiet HEAD || echo ' + local changes')"
cpu="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cores"
simd="$(grep -o -m1 -w 'avx512f' /proc/cpuinfo || grep -o -m1 -w 'avx2' /proc/cpuinfo || echo portable)"
: > "$rows"
ran=()

run_step() {
  local name=$1 outputs=$2
  shift 2
  local load0 t0 t1 rc=0
  load0=$(cut -d' ' -f1-3 /proc/loadavg)
  t0=$(date +%s)
  echo "== $name: $*" >&2
  # A step that fails is recorded, not hidden: `crosscheck bench` exits 1 when its
  # leanness check fails, after writing its table.
  "$@" || rc=$?
  t1=$(date +%s)
  echo "| $name | $outputs | $commit | $(date -u +%Y-%m-%dT%H:%MZ) | $cpu | $simd | $((t1 - t0)) | $load0 | $(cut -d' ' -f1-3 /proc/loadavg) | $rc |" >> "$rows"
  ran+=("$name")
  [ "$rc" = 0 ] || failed=1
}
failed=0

for step in "${steps[@]}"; do
  case $step in
    perf)
      run_step perf scenes/perf/charts/perf.md \
        cargo run --release -p crosscheck -- bench --table --iterations 5 --out scenes/perf/charts ;;
    latency)
      run_step latency scenes/perf/charts/latency.md \
        cargo run --release -p quadraster-lab --example latency -- --frames 7 --clicks 20 \
        --out scenes/perf/charts/latency.md ;;
    latency-wgsl)
      # Inspector clicks on the WGSL scene materials at 640x480, the floor issue 22 sets
      # for the executor (docs/wgsl.md). A timing: quiet machine.
      run_step latency-wgsl scenes/perf/charts/latency_wgsl.md \
        cargo run --release -p quadraster-lab --example latency -- --only clicks \
        --scene wgsl/ --size 640x480 --clicks 20 --out scenes/perf/charts/latency_wgsl.md ;;
    cost)
      run_step cost "scenes/perf/charts/cost_*" \
        cargo run --release -p quadraster-lab --example cost_curves -- --frames 5 ;;
    glints)
      # The example's stdout is the whole of glint_table.md (its header says how the
      # talk's GTX 980 times are scaled); per-frame times go to stderr.
      run_step glints scenes/glints/charts/ \
        bash -c 'cargo run --release -p quadraster-lab --example glint_table > scenes/glints/charts/glint_table.md.tmp \
          && mv scenes/glints/charts/glint_table.md.tmp scenes/glints/charts/glint_table.md' ;;
    zk16-cells)
      # The published ZK16 kernel per cell: frame times per SIMD level and callgrind
      # instructions a cell (the example writes the file itself).
      run_step zk16-cells scenes/glints/charts/zk16_cells.md \
        cargo run --release -p quadraster-lab --example zk16_cells ;;
    glint-normal-map)
      # The normal-mapped and elongated glints' printed figures (the tests assert them).
      run_step glint-normal-map scenes/glints/charts/glint_normal_map.txt \
        bash -o pipefail -c '{ echo "# cargo test --release -p quadraster --test library -- glint_normal_map:: glints_elongated:: --nocapture --test-threads 1"; \
          cargo test --release -q -p quadraster --test library -- glint_normal_map:: glints_elongated:: --nocapture --test-threads 1 2>&1 \
          | sed "s/^\.*//" | grep -E "^(flat map|converged|sparkles|elongated|published)"; } > scenes/glints/charts/glint_normal_map.txt.tmp \
          && mv scenes/glints/charts/glint_normal_map.txt.tmp scenes/glints/charts/glint_normal_map.txt' ;;
    glint-stability)
      # The orbit and pan measurements of every glint method and variant (the test's
      # stderr; the test asserts the bounds).
      run_step glint-stability scenes/glints/charts/glint_stability.txt \
        bash -o pipefail -c '{ echo "# cargo test --release -p quadraster-lab --test lab glint_stability:: -- --nocapture"; \
          cargo test --release -q -p quadraster-lab --test lab glint_stability:: -- --nocapture 2>&1 \
          | sed "s/^\.*//" | grep -E "orbit step|smaller step| pan: "; } > scenes/glints/charts/glint_stability.txt.tmp \
          && mv scenes/glints/charts/glint_stability.txt.tmp scenes/glints/charts/glint_stability.txt' ;;
    specular)
      # Each printed table goes beside its chart as SCENE-chart.md.
      for s in glossy_teapot far_spheres sponza_glossy; do
        run_step "specular $s" "scenes/specular/charts/$s-chart.*" \
          bash -c '"$0" chart "scenes/specular/$1.toml" --out scenes/specular/charts \
          > "scenes/specular/charts/$1-chart.md"' "$q" "$s"
      done
      # The teapot against a Gaussian (1/(2 pi)) reference, beside the box one.
      mkdir -p scenes/specular/charts/gaussian
      run_step "specular glossy_teapot gaussian" scenes/specular/charts/gaussian/ \
        bash -c '"$0" chart scenes/specular/glossy_teapot.toml --pixel-filter gaussian \
        --out scenes/specular/charts/gaussian > scenes/specular/charts/gaussian/glossy_teapot-chart.md' "$q" ;;
    stability)
      # The table (stdout) goes beside the CSV and chart, as SCENE-stability-PATH.md.
      st=scenes/specular/charts/stability
      mkdir -p "$st"
      run_step "stability glossy_teapot pan" "$st/" \
        bash -c '"$0" stability scenes/specular/glossy_teapot.toml --path pan --frames 16 \
        --out "$1" > "$1/glossy_teapot-stability-pan.md"' "$q" "$st"
      run_step "stability far_spheres orbit" "$st/" \
        bash -c '"$0" stability scenes/specular/far_spheres.toml --path orbit --frames 16 \
        --out "$1" > "$1/far_spheres-stability-orbit.md"' "$q" "$st" ;;
    reference)
      run_step reference scenes/specular/charts/reference_truth.md \
        cargo run --release -p quadraster-lab --example reference_truth -- \
        --out scenes/specular/charts/reference_truth.md ;;
    normal-map-filters)
      # The speed-accuracy chart of the normal-map filters (none, Toksvig, vMF, LEAN,
      # CLEAN) on two maps; the example writes the table and both charts.
      run_step normal-map-filters scenes/specular/charts/normal_map_filters/ \
        cargo run --release -p quadraster-lab --example normal_map_filters -- \
        --out scenes/specular/charts/normal_map_filters ;;
    deferred)
      # Deferred shading's three footprint sources against forward and the reference,
      # the lighting source's edge pixels by kind, G-buffer bytes and pass times.
      run_step deferred scenes/specular/charts/deferred/ \
        cargo run --release -p quadraster-lab --example deferred -- \
        --out scenes/specular/charts/deferred ;;
    deferred-stability)
      # Each deferred footprint source's flicker beside forward's on the stability
      # paths (glossy_teapot pan, far_spheres orbit), three filters.
      run_step deferred-stability "scenes/specular/charts/deferred/stability*" \
        cargo run --release -p quadraster-lab --example deferred_stability -- \
        --out scenes/specular/charts/deferred ;;
    crosscheck)
      # quadraster against lavapipe: the top-level scenes, the glint port and frames
      # with their budgets, and the planted mistakes (crosscheck/README.md's tables).
      run_step crosscheck crosscheck/charts/agreement.md \
        cargo run --release -p crosscheck --example agreement -- \
        --out crosscheck/charts/agreement.md ;;
    crosscheck-deferred)
      # quadraster's deferred path against its WGSL port: the lighting pass on
      # quadraster's G-buffer, the whole frame, the planted mistakes (docs/cross-check.md).
      run_step crosscheck-deferred crosscheck/charts/deferred.md \
        cargo run --release -p crosscheck --example deferred -- \
        --out crosscheck/charts/deferred.md ;;
    crosscheck-wgsl)
      # shader.wgsl through quadraster's WGSL executor against lavapipe and the Rust
      # shaders on the cross-check's scenes, under its budgets (docs/wgsl.md).
      run_step crosscheck-wgsl crosscheck/charts/wgsl_agreement.md \
        cargo run --release -p crosscheck --example wgsl_agreement -- \
        --out crosscheck/charts/wgsl_agreement.md ;;
    crosscheck-foreign)
      # WGSL shaders written by the wgpu authors, read from the wgpu crates' sources as
      # cargo resolved them, through the WGSL executor against lavapipe (docs/wgsl.md).
      run_step crosscheck-foreign crosscheck/charts/foreign_wgsl.md \
        cargo run --release -p crosscheck --example foreign_wgsl -- \
        --out crosscheck/charts/foreign_wgsl.md ;;
    wgsl-speed)
      # The WGSL executor on shader.wgsl against the Rust shader, ms per frame on the
      # cross-check's scenes (docs/wgsl.md, docs/performance.md). A timing: quiet machine.
      run_step wgsl-speed wgsl/charts/speed.md \
        cargo run --release -p crosscheck --example wgsl_speed -- --out wgsl/charts/speed.md ;;
    *)
      echo "unknown step '$step' (perf, latency, latency-wgsl, cost, glints, zk16-cells, glint-normal-map, glint-stability, specular, stability, reference, normal-map-filters, deferred, deferred-stability, crosscheck, crosscheck-deferred, crosscheck-wgsl, crosscheck-foreign, wgsl-speed)" >&2
      rm -f "$rows"
      exit 2 ;;
  esac
done
# The stamp: this run's rows, then the rows of the steps it did not run, as they were.
{
  echo "# Regeneration stamp"
  echo
  echo "Every committed table and chart that the docs quote comes from a step of"
  echo "\`bash scenes/regenerate.sh\` (a figure held by a test's constant is asserted by that test;"
  echo "docs/claims/ names the source of each figure). Each row"
  echo "is the last run of its step: the commit it ran on (\"+ local changes\" where the tree"
  echo "differed from it), the date, the machine, its seconds, the load average before and"
  echo "after, and its exit status."
  echo
  echo "| step | outputs | commit | date | CPU | SIMD | seconds | load before | load after | exit |"
  echo "| --- | --- | --- | --- | --- | --- | ---: | --- | --- | ---: |"
  cat "$rows"
  if [ -f "$stamp" ]; then
    { grep '^| ' "$stamp" | grep -v -e '^| step |' -e '^| --- |' || true; } | while IFS= read -r row; do
      name=$(echo "$row" | cut -d'|' -f2 | sed 's/^ *//; s/ *$//')
      keep=1
      for r in "${ran[@]}"; do [ "$r" = "$name" ] && keep=0; done
      if [ "$keep" = 1 ]; then echo "$row"; fi
    done
  fi
} > "$tmp"
rm -f "$rows"
mv "$tmp" "$stamp"
echo "stamped $stamp" >&2
exit "$failed"
