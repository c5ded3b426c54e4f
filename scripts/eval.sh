#!/usr/bin/env bash
# Regenerates the `mograph eval` tables of BENCHMARKS.md (between the eval markers) from
# ../shared/data, and keeps every table's JSON and markdown under out/eval/. The plots
# (`--plots`) go to docs/plots/ and are linked under their table.
#   scripts/eval.sh [DATA]          NET=path/to/section.mgtn for the transition-network column
#                                   (default out/eval/bn-net.mgtn; TRAIN_NET=1 trains it there
#                                   when it is missing: about 9 minutes plus building burn;
#                                   ONLY="bn-pose-search ..." reruns only the tables named)
#
# Splits (held-out takes are never in the graph):
#   Bandai Namco: the sorted list of all .bvh.gz takes; `awk 'NR % 5 == 1'` is the test part.
#   Bandai Namco, network split: `NR % 5 == 0` is the test part, the takes the transition
#     network in $NET was held out from (trained on bn-net-train.txt, tested on
#     bn-net-test.txt), so its column is measured on motion it never saw.
#   CMU exp-map: its train folder; every action's `_5` take plus directing_traffic_4 held out.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=$(realpath "${1:-../shared/data}")
OUT=out/eval
mkdir -p "$OUT" docs/plots
[ -n "${ONLY:-}" ] || rm -f docs/plots/*.png # every plot is redrawn by the runs below (their --plots)
cargo build -q --release -p mograph --no-default-features # eval needs no training (burn)
M=./target/release/mograph

bn=$DATA/bandai-namco-research
ls "$bn"/dataset-1/*.bvh.gz "$bn"/dataset-2/*.bvh.gz | sort > "$OUT/bn-all.txt"
# Two pairs of Bandai Namco takes share frames: dataset-2's walk-turn-left_normal_033
# repeats 135 frames of _029, and walk-turn-right_normal_033 125 frames of _029 (`mograph
# eval` refuses a test take that repeats frames of the train part). A take whose partner
# is in the train part is dropped from the test part, so the splits stay the NR % 5 ones.
partner() { # a take of one of those pairs -> the other one
  case "$1" in
    *_029.bvh.gz) echo "${1%_029.bvh.gz}_033.bvh.gz" ;;
    *_033.bvh.gz) echo "${1%_033.bvh.gz}_029.bvh.gz" ;;
  esac
}
held_out() { # test list, train list: the test list without takes sharing frames with train
  local t
  while read -r t; do
    case "$t" in
      */dataset-2_walk-turn-left_normal_029.bvh.gz | */dataset-2_walk-turn-left_normal_033.bvh.gz | \
        */dataset-2_walk-turn-right_normal_029.bvh.gz | */dataset-2_walk-turn-right_normal_033.bvh.gz)
        grep -qxF "$(partner "$t")" "$2" && { echo "note: $(basename "$t") shares frames with a training take: not a test take" >&2; continue; } ;;
    esac
    echo "$t"
  done < "$1"
}
awk 'NR % 5 == 1' "$OUT/bn-all.txt" > "$OUT/bn-test.txt"
awk 'NR % 5 != 1' "$OUT/bn-all.txt" > "$OUT/bn-train.txt"
awk 'NR % 5 == 0' "$OUT/bn-all.txt" > "$OUT/bn-net-test.txt"
awk 'NR % 5 != 0' "$OUT/bn-all.txt" > "$OUT/bn-net-train.txt"
for split in bn bn-net; do
  held_out "$OUT/$split-test.txt" "$OUT/$split-train.txt" > "$OUT/$split-test.kept"
  mv "$OUT/$split-test.kept" "$OUT/$split-test.txt"
done
cmu=$DATA/cmu-expmap-dmgnn/train
find "$cmu" -name '*.txt.gz' | sort > "$OUT/cmu-all.txt"
grep -E '_5\.txt\.gz$|directing_traffic_4\.txt\.gz$' "$OUT/cmu-all.txt" > "$OUT/cmu-test.txt"
grep -vE '_5\.txt\.gz$|directing_traffic_4\.txt\.gz$' "$OUT/cmu-all.txt" > "$OUT/cmu-train.txt"
# Validation splits cut from the training parts only, for choosing defaults
# (builder/examples/foot_diag.rs); no table below uses them.
grep '_4\.txt' "$OUT/cmu-train.txt" > "$OUT/cmu-val-test.txt"
grep -v '_4\.txt' "$OUT/cmu-train.txt" > "$OUT/cmu-val-train.txt"
awk 'NR % 4 == 1' "$OUT/bn-train.txt" > "$OUT/bn-val-test.txt"
awk 'NR % 4 != 1' "$OUT/bn-train.txt" > "$OUT/bn-val-train.txt"
held_out "$OUT/bn-val-test.txt" "$OUT/bn-val-train.txt" > "$OUT/bn-val-test.kept"
mv "$OUT/bn-val-test.kept" "$OUT/bn-val-test.txt"

# The network column's network: trained on the bn-net-train takes, held out from bn-net-test
# (made from Bandai Namco data, so it stays out of the repository; see data/nets/README.md).
NET=${NET:-$OUT/bn-net.mgtn}
if [ ! -f "$NET" ] && [ "${TRAIN_NET:-0}" = 1 ]; then
  cargo build -q --release -p mograph --features train --example train_transitions
  ./target/release/examples/train_transitions "@$OUT/bn-net-train.txt" --test "@$OUT/bn-net-test.txt" \
    --minutes 9 --out "$NET" > "$OUT/bn-net.train.txt"
  cargo build -q --release -p mograph --no-default-features # $M again, without burn
fi
net_args=()
if [ -f "$NET" ]; then
  net_args=(--transition-net "$NET")
else
  echo "note: no transition network at $NET, so no network column (TRAIN_NET=1 trains one)" >&2
fi

run() { # name, eval args...
  local name=$1
  shift
  # ONLY="name ..." reruns just those tables and reassembles the section from the others'
  # kept markdown (a timing table re-measured on a quiet machine, say).
  if [ -n "${ONLY:-}" ] && [[ " $ONLY " != *" $name "* ]]; then
    [ -f "$OUT/$name.md" ] || { echo "ONLY: no earlier $OUT/$name.md to reuse" >&2; exit 1; }
    return
  fi
  echo "== $name: mograph eval $*" >&2
  echo "mograph eval $*" > "$OUT/$name.cmd"
  local t0=$SECONDS
  $M eval "$@" --json "$OUT/$name.json" --markdown "$OUT/$name.md" > /dev/null
  echo "$((SECONDS - t0))" > "$OUT/$name.seconds"
}

BN=(--train "@$OUT/bn-train.txt" --test "@$OUT/bn-test.txt")
BNN=(--train "@$OUT/bn-net-train.txt" --test "@$OUT/bn-net-test.txt")
CMU=(--train "@$OUT/cmu-train.txt" --test "@$OUT/cmu-test.txt")

run bn-prediction-h36m prediction "${BN[@]}" --preset h36m
run cmu-prediction-h36m prediction "${CMU[@]}" --preset h36m --windows 400 --jumps 0,1,2,4,6 --plots docs/plots/cmu-prediction-h36m
run cmu-prediction-humaneva prediction "${CMU[@]}" --preset humaneva --windows 400
run bn-completion completion "${BN[@]}" --fps 30 --windows 300 --pairs 20
run bn-net-completion completion "${BNN[@]}" --fps 30 --windows 300 --pairs 20 "${net_args[@]}"
run cmu-completion completion "${CMU[@]}" --fps 30 --gap-stride 10 --windows 300 --pairs 20 "${net_args[@]}"
# The same completions with the search's foot-slide term (CompletionOptions::slide_weight,
# off by default; 0.1 chosen on the bn-val split, docs/foot-slide.md).
run bn-completion-slide completion "${BN[@]}" --fps 30 --windows 300 --pairs 20 --slide-weight 0.1
run cmu-completion-slide completion "${CMU[@]}" --fps 30 --gap-stride 10 --windows 300 --pairs 20 --slide-weight 0.1
# The same completions ending where the end pose stands (RestoreOptions::place_end with the
# search's placement cost, weight 2 chosen on the bn-val split; README "Ending where the end
# pose stands").
run bn-completion-placed completion "${BN[@]}" --fps 30 --windows 300 --pairs 20 --place-end
run cmu-completion-placed completion "${CMU[@]}" --fps 30 --gap-stride 10 --windows 300 --pairs 20 --place-end
run bn-pose-search pose-search "${BN[@]}" --queries 1000 --threshold 0.05 --plots docs/plots/bn-pose-search

# Assemble the BENCHMARKS.md section.
sec=$OUT/section.md
{
  echo "<!-- eval:begin (generated by scripts/eval.sh; edit the script, not this section) -->"
  echo
  echo "Assembled $(date -u '+%Y-%m-%d %H:%M UTC') (each table says when it ran: with ONLY, the others are kept from their last run) on $(nproc) cores ($(uname -sm)), $(rustc --version | cut -d' ' -f1-2), release build; load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)."
  echo "Bandai Namco: $(wc -l < "$OUT/bn-train.txt") train / $(wc -l < "$OUT/bn-test.txt") test takes (sorted list, NR % 5 == 1 held out). CMU exp-map: $(wc -l < "$OUT/cmu-train.txt") train / $(wc -l < "$OUT/cmu-test.txt") test takes. Transition network: $( [ -f "$NET" ] && echo "$NET ($(stat -c %s "$NET") bytes)" || echo none)."
  for name in bn-prediction-h36m cmu-prediction-h36m cmu-prediction-humaneva bn-completion bn-net-completion cmu-completion \
    bn-completion-slide cmu-completion-slide bn-completion-placed cmu-completion-placed bn-pose-search; do
    echo
    echo "### $name"
    echo
    echo "\`$(cat "$OUT/$name.cmd")\` (ran $(date -u -r "$OUT/$name.md" '+%Y-%m-%d %H:%M UTC'), $(cat "$OUT/$name.seconds") s; JSON: \`out/eval/$name.json\`)"
    echo
    cat "$OUT/$name.md"
    for png in $(ls docs/plots/"$name"-*.png 2> /dev/null); do
      echo
      echo "![$name: $(basename "$png" .png | sed "s/^$name-//")]($png)"
    done
  done
  echo
  echo "<!-- eval:end -->"
} > "$sec"
if grep -q '<!-- eval:begin' BENCHMARKS.md; then
  awk -v f="$sec" '/<!-- eval:begin/ {while ((getline l < f) > 0) print l; skip = 1} !skip {print} /<!-- eval:end -->/ {skip = 0}' \
    BENCHMARKS.md > "$OUT/BENCHMARKS.md.new"
  mv "$OUT/BENCHMARKS.md.new" BENCHMARKS.md
else
  { echo; echo "## Evaluation (issue 6): \`scripts/eval.sh\`"; echo; cat "$sec"; } >> BENCHMARKS.md
fi
echo "wrote $sec and BENCHMARKS.md" >&2
