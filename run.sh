#!/usr/bin/env bash
# The main job: set up (when needed), run the graph on a scenario, record the run
# to bags/<scenario>-<time>/, and write the analysis (metrics + plots) to reports/<same name>/.
#   ./run.sh [--real-time] [SCENARIO] [-- PLANT_ROS_ARGS...]   (default: full_speed_acc; see
#   config/scenarios/; a YAML path works too. After --: the plant's -p overrides, e.g.
#   -- -p plant:vehicle.mass:=2100.0, as python -m ebooster_tools.campaign rerun passes them)
# By default the graph runs in lockstep (deterministic, as fast as the machine allows: on a
# 2-core machine 0.8-2.1 x real time by its load); --real-time paces it to the wall clock, as
# another ADAS stack publishing in real time needs (README, "Run modes").
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$ROOT"
mode=(--lockstep); pace="in lockstep"
scenario=""
plant_args=()
while [[ $# -gt 0 ]]; do
  arg="$1"; shift
  case "$arg" in
    --real-time) mode=(); pace="in real time" ;;
    --) plant_args=("$@"); break ;;
    -*) echo "unknown option '$arg'; usage: ./run.sh [--real-time] [SCENARIO] [-- PLANT_ROS_ARGS]" >&2
        exit 2 ;;
    *) [[ -z "$scenario" ]] || { echo "one scenario only ('$scenario', '$arg')" >&2; exit 2; }
       scenario="$arg" ;;
  esac
done
scenario="${scenario:-full_speed_acc}"
[[ -f "config/scenarios/$scenario.yaml" || -f "$scenario" ]] \
  || { echo "no scenario '$scenario'; have: $(ls config/scenarios | sed 's/.yaml//' | xargs)"; exit 2; }
./scripts/setup.sh
# shellcheck disable=SC1091
source scripts/env.sh
name="$(basename "$scenario" .yaml)-$(date +%Y%m%d-%H%M%S)"
bag="bags/$name"
export EBOOSTER_RUN_DIR="$ROOT/.run/$name"
trap './scripts/stop_graph.sh >/dev/null' EXIT INT TERM
duration=$(python -c "import yaml,sys; print(yaml.safe_load(open(sys.argv[1]))['duration'])" \
  "$( [[ -f "$scenario" ]] && echo "$scenario" || echo "config/scenarios/$scenario.yaml")")
echo "[run] scenario $scenario, ${duration} s of sim time $pace; bag $bag"
./scripts/start_graph.sh "$scenario" "$bag" "${mode[@]}" -- "${plant_args[@]}"
plant_pid="$(cat "$EBOOSTER_RUN_DIR/plant.pid")"
while kill -0 "$plant_pid" 2>/dev/null; do sleep 1; done
./scripts/stop_graph.sh > /dev/null
trap - EXIT INT TERM
grep -h "scenario done" "$EBOOSTER_RUN_DIR/logs/plant.log" | sed 's/^.*scenario done/[run] plant: scenario done/' || true
echo "[run] analysing $bag"
python -m ebooster_tools.analyse "$bag" --out "reports/$name"
echo "[run] bag:    $bag"
echo "[run] report: reports/$name/report.html (plot reports/$name/summary.png)"
