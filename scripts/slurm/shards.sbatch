#!/bin/sh
# A campaign as a Slurm job array: task i of n runs shard i/n into its own catalog; when all are
# done, merge them (docs/scale-out.md):
#   sbatch --array=1-16 scripts/slurm/shards.sbatch
#   pucker catalog merge tri44_m16.h5 shards/tri44_m16.shard-*-of-16.h5
# The shards are contiguous slices of the work list; a shard that was cut off (time limit,
# preemption) is continued by submitting the same array task again: it runs with --resume.
# Edit CAMPAIGN (any enumerate or candidates options but --catalog/--shard) and the #SBATCH
# lines for the cluster.
#SBATCH --job-name=pucker-shards
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --time=24:00:00
#SBATCH --output=shards/slurm-%A_%a.out
set -eu
CAMPAIGN=${CAMPAIGN:-"enumerate --array 4,4 --gamma 20 --max-impurities 16"}
NAME=${NAME:-tri44_m16}
PUCKER=${PUCKER:-pucker}
: "${SLURM_ARRAY_TASK_ID:?submit with sbatch --array=1-N}"
i=$SLURM_ARRAY_TASK_ID
n=${SLURM_ARRAY_TASK_COUNT:?}
# Slurm numbers tasks as the --array range says; pucker wants 1 <= i <= n
if [ "${SLURM_ARRAY_TASK_MIN:-1}" -eq 0 ]; then i=$((i + 1)); fi
mkdir -p shards
out="shards/$NAME.shard-$i-of-$n.h5"
# --resume creates the catalog the first time and continues it after a cut-off run
exec $PUCKER $CAMPAIGN --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet --resume \
    --shard "$i/$n" --catalog "$out"
