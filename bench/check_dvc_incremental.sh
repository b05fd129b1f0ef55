#!/usr/bin/env bash
# Manual check of the incremental pipeline (issue 14), in a fresh clone: not a test, it runs the
# whole pipeline once (≈ 5 min on a quiet 2-core machine, more while numba
# compiles for the new folder) and then only what a
# new day needs.
#
#   . .venv/bin/activate; bench/check_dvc_incremental.sh [CLONE_DIR]
#
# 1. `dvc repro` in the clone;
# 2. the ingest stage's command again on unchanged raw data -> `dvc status` up to date (the
#    catalog and every data/processed/<day>/ byte-identical);
# 3. a third day (a copy of demo_day2 under the id demo_day3, calibrated from demo_day2's car,
#    entered in params.yaml) -> `dvc repro ingest`, then `dvc status` lists only demo_day3's
#    stages and trend (whose dep data/catalog.duckdb now holds a third day); `dvc repro` then runs exactly those.
set -euo pipefail
src=$(git rev-parse --show-toplevel)
dir=${1:-$(mktemp -d)/lapcal}
git clone -q "$src" "$dir"
cd "$dir"
export PYTHONPATH=$PWD

changed() {  # stage names `dvc status` reports, one a line, sorted
  dvc status | grep -E '^[^[:space:]].*:$' | sed 's/:$//' | sort || true
}

echo "== 1. dvc repro (everything)"
dvc repro -q

sums() { find data/catalog.duckdb data/processed -type f -exec md5sum {} + | sort; }

echo "== 2. ingest again, nothing changed"
sum_before=$(sums)
lapcal-ingest --all data/raw --keep-going -q
sum_after=$(sums)
if [ "$sum_before" != "$sum_after" ]; then
  # the known first-run gap (docs/architecture.md): a day whose base car did not exist yet at the
  # first ingest is re-ingested once; settle it and check again
  echo "known gap: the first re-ingest changed:"; diff <(echo "$sum_before") <(echo "$sum_after") | grep '^>' || true
  dvc repro -q
  sum_before=$(sums)
  lapcal-ingest --all data/raw --keep-going -q
  sum_after=$(sums)
fi
[ "$sum_before" == "$sum_after" ] || { echo "FAIL: an unchanged ingest changed output bytes"; exit 1; }
[ -z "$(changed)" ] || { echo "FAIL: dvc status after an unchanged ingest:"; changed; exit 1; }
echo "ok: outputs byte-identical, dvc status up to date"

echo "== 3. a third day"
cp -r data/raw/demo_day2 data/raw/demo_day3
sed -i 's/^testday: demo_day2$/testday: demo_day3/' data/raw/demo_day3/testday.yaml
python - <<'EOF'
from pathlib import Path
p = Path("params.yaml")
s = p.read_text()
anchor = "  demo_day2:"
i = s.index(anchor)
j = s.index("\n\n", i)  # the end of the testdays block
p.write_text(s[:j] + "\n  demo_day3:\n    vehicle: calibrated/demo_day2" + s[j:])
EOF
dvc repro -q ingest
got=$(changed | tr '\n' ' ')
want="calibrate@demo_day3 report@demo_day3 simulate@demo_day3 trend "  # trend: the catalog's dates
[ "$got" == "$want" ] || { echo "FAIL: after ingesting the third day, dvc status lists: $got (want: $want)"; exit 1; }
ran=$(dvc repro 2>&1 | grep -o "Running stage '[^']*'" | sed "s/Running stage //; s/'//g" | sort | tr '\n' ' ')
want="calibrate@demo_day3 report@demo_day3 simulate@demo_day3 trend "
[ "$ran" == "$want" ] || { echo "FAIL: dvc repro ran: $ran (want: $want)"; exit 1; }
echo "ok: a third day ran only its own stages and trend: $ran"
echo "clone left in $dir"
