#!/usr/bin/env bash
# A campaign split over a Slurm job array: one shard a task, then one merge.
#
#   sbatch --array=0-15 scripts/slurm-campaign.sh data/scenarios/noisy_tracking.toml 100000 16
#   # when every task is done (or as a dependent job: --dependency=afterok:<array job id>):
#   cargo ofsim campaign-merge campaign-parts/part-*.json --out campaign.json
#
# Each task flies the runs whose index is its SLURM_ARRAY_TASK_ID modulo the shard count and
# writes its part; `campaign-merge` refuses parts of different campaigns and a shard missing or
# given twice, and its JSON is the unsharded campaign's, bit for bit. Build once before
# submitting (`cargo build --release -p ofcli`) so that the tasks do not race to compile.
#SBATCH --job-name=ofuav-campaign
#SBATCH --cpus-per-task=4
#SBATCH --time=04:00:00
#SBATCH --output=campaign-parts/slurm-%A_%a.out
set -euo pipefail
scenario=${1:?scenario file}
runs=${2:?runs per profile}
shards=${3:?number of shards (the array's size)}
profiles=${PROFILES:-all}
task=${SLURM_ARRAY_TASK_ID:?run under sbatch --array}
mkdir -p campaign-parts
exec ./target/release/ofsim campaign "$scenario" --profiles "$profiles" --runs "$runs" \
    --shard "$task/$shards" --quiet --out "campaign-parts/part-$task.json"
