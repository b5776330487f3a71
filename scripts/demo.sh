#!/usr/bin/env bash
# End-to-end demo: the train simulator and the track node as two processes over DDS on the
# paper's soft-to-stiff case, then the replay of the recorded run.
# Leaves out/run/run.mcap, out/run/run.rrd and out/run/replay/.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$((RANDOM % 100 + 100))}
export ROS_LOG_DIR=${ROS_LOG_DIR:-$(mktemp -d)}
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
rm -rf out/run && mkdir -p out/run
"$VENV/bin/track_response" --ros-args --params-file config/track_response.yaml \
    -p mcap_path:=out/run/run.mcap -p rrd_path:=out/run/run.rrd \
    > >(tee out/run/track_response.log) 2>&1 &
node=$!
trap 'kill -TERM $node 2>/dev/null || true' EXIT
"$VENV/bin/train_simulator" --ros-args --params-file config/track_response.yaml \
    --params-file config/train_simulator.yaml
# the node may lag behind the stamps: wait until it has finished every passage
passages=$(sed -n 's/^ *passages: *\([0-9]*\).*/\1/p' config/train_simulator.yaml)
for _ in $(seq 600); do
    grep -q "passage ${passages} done" out/run/track_response.log && break
    sleep 0.5
done
kill -TERM $node && wait $node || true
trap - EXIT
"$VENV/bin/transrad-replay" out/run/run.mcap -o out/run/replay
ls -l out/run
