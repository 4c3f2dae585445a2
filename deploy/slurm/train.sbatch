#!/bin/bash
# One training run on a Slurm allocation: the learner on the first node, one `actor work` per
# other node (srun), each stepping as many environments as it has CPUs. With a single node the
# learner runs its actors itself (--local-actors). Submit from the folder that holds runs/ (or
# pass --chdir):
#
#   sbatch --nodes=5 deploy/slurm/train.sbatch                       # the embedded quick config
#   WINDFARM_CONFIG=configs/my.toml sbatch --nodes=9 deploy/slurm/train.sbatch
#
# Environment (srun passes it on to every step):
#   WINDFARM_BIN      folder of the learner and actor binaries (default target/release)
#   WINDFARM_CONFIG   run config (default: the embedded quick config)
#   WINDFARM_PORT     the learner's port (default 50051)
#   WINDFARM_TOKEN    bearer token (default: a random one for this job)
#   WINDFARM_TLS_CERT, WINDFARM_TLS_KEY, WINDFARM_TLS_CA   TLS (see deploy/make-secrets.sh; the
#                     certificate must name the learner's node: WINDFARM_TLS_NAMES)
# Resubmitting continues the run from its newest checkpoint (--resume-existing); scancel sends
# SIGTERM, on which the learner writes a stop checkpoint.
#SBATCH --job-name=windfarm-train
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=4
#SBATCH --signal=TERM@60
#SBATCH --output=slurm-windfarm-train-%j.out
set -euo pipefail
# The job runs in its working folder: the submission folder, or sbatch --chdir.
bin="${WINDFARM_BIN:-target/release}"
port="${WINDFARM_PORT:-50051}"
cpus="${SLURM_CPUS_PER_TASK:-1}"
if [ -z "${WINDFARM_TOKEN:-}" ]; then
  WINDFARM_TOKEN="$(od -An -N24 -tx1 /dev/urandom | tr -d ' \n')"
fi
export WINDFARM_TOKEN

mapfile -t nodes < <(scontrol show hostnames "${SLURM_JOB_NODELIST:?not inside a Slurm job}")
learner_node="${nodes[0]}"
actor_nodes=$(( ${#nodes[@]} - 1 ))

learner_args=(train --listen "0.0.0.0:$port" --runs-dir runs --resume-existing)
if [ -n "${WINDFARM_CONFIG:-}" ]; then
  learner_args+=(--config "$WINDFARM_CONFIG")
fi
actor_args=(work --learner "http://$learner_node:$port" --envs "$cpus")
if [ -n "${WINDFARM_TLS_CERT:-}" ]; then
  learner_args+=(--tls-cert "$WINDFARM_TLS_CERT" --tls-key "${WINDFARM_TLS_KEY:?with WINDFARM_TLS_CERT}")
  actor_args+=(--tls-ca "${WINDFARM_TLS_CA:?with WINDFARM_TLS_CERT}")
fi
if [ "$actor_nodes" -eq 0 ]; then
  learner_args+=(--local-actors "$(( cpus > 1 ? cpus - 1 : 1 ))")
else
  learner_args+=(--threads "$cpus")
fi

srun --nodes=1 --ntasks=1 --nodelist="$learner_node" "$bin/learner" "${learner_args[@]}" &
learner_pid=$!
if [ "$actor_nodes" -gt 0 ]; then
  # Actors retry until the learner listens, and leave when it says the run is over.
  srun --nodes="$actor_nodes" --ntasks="$actor_nodes" --exclude="$learner_node" \
    "$bin/actor" "${actor_args[@]}" &
fi
wait "$learner_pid"
wait
