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
"$VENV/bin/track_response" --ros-args --params-file config/track_response.yaml &
node=$!
trap 'kill -TERM $node 2>/dev/null || true' EXIT
"$VENV/bin/train_simulator" --ros-args --params-file config/track_response.yaml \
    --params-file config/train_simulator.yaml
sleep 2                       # let the node publish its last frames and the final status
kill -TERM $node && wait $node || true
trap - EXIT
"$VENV/bin/transrad-replay" out/run/run.mcap -o out/run/replay
ls -l out/run
