#!/bin/sh
# A campaign as one MPI job (docs/scale-out.md): rank 0 writes the catalog, the other ranks relax
# and prove; the catalog equals a one-process run for any number of ranks.
#   sbatch --ntasks=64 scripts/slurm/mpi.sbatch
# A job that was killed (time limit, node failure, a dead rank) is continued by submitting it
# again: it runs with --resume. One rank per core as here, or one rank per node with
# --cpus-per-task=CORES and --threads CORES added to CAMPAIGN: the catalog is the same.
#SBATCH --job-name=pucker-mpi
#SBATCH --ntasks=64
#SBATCH --cpus-per-task=1
#SBATCH --time=24:00:00
#SBATCH --output=slurm-%j.out
set -eu
CAMPAIGN=${CAMPAIGN:-"enumerate --array 4,4 --gamma 20 --max-impurities 16"}
CATALOG=${CATALOG:-tri44_m16.h5}
PUCKER=${PUCKER:-pucker}
# srun starts the ranks through Slurm's PMI; `mpirun` inside the allocation works as well
exec srun $PUCKER $CAMPAIGN --quiet --resume --catalog "$CATALOG"
