# A training run on one workstation: one learner, N actors, TLS and a bearer token on the wire.
#
#   bash deploy/build-images.sh                       # images + deploy/secrets/ (once)
#   docker compose -f deploy/compose.yaml up          # the quick config to a finished run
#   docker compose -f deploy/compose.yaml up --scale actor=4
#   docker compose -f deploy/compose.yaml down        # the runs/ and box volumes stay
#
# (`docker-compose` where the compose plugin is not installed.) The run folder is in the volume
# `runs` (`docker compose run --rm --entrypoint ls learner /runs/quick`); a stopped or restarted
# learner continues from its newest checkpoint (`--resume-existing`). Another config: mount it and
# add `--config /config/my.toml` to the learner's command (see deploy/README.md).
services:
  learner:
    image: windfarm-learner:${WINDFARM_IMAGE_TAG:-latest}
    command:
      - train
      - --listen=0.0.0.0:50051
      - --runs-dir=/runs
      - --metrics-listen=0.0.0.0:9100
      - --tls-cert=/run/secrets/learner.pem
      - --tls-key=/run/secrets/learner.key
      - --resume-existing
      # One libtorch thread: the actors share the workstation's cores, and OpenMP's spinning
      # threads slow everything down when the cores are busy.
      - --threads=1
    env_file: ${WINDFARM_SECRETS:-./secrets}/token.env
    secrets: [learner.pem, learner.key]
    volumes:
      - runs:/runs
    ports:
      # Prometheus metrics for the workstation: http://127.0.0.1:9100/metrics
      - "127.0.0.1:${WINDFARM_METRICS_PORT:-9100}:9100"
    # SIGTERM: stop checkpoint, exit 0 in seconds.
    stop_grace_period: 30s

  actor:
    image: windfarm-actor:${WINDFARM_IMAGE_TAG:-latest}
    command: ["work", "--envs", "1"]
    environment:
      WINDFARM_LEARNER: https://learner:50051
      WINDFARM_TLS_CA: /run/secrets/ca.pem
    env_file: ${WINDFARM_SECRETS:-./secrets}/token.env
    secrets: [ca.pem]
    volumes:
      - boxes:/cache/boxes
    depends_on: [learner]
    # An actor that crashes comes back; one the learner sent home (run over) stays down.
    restart: on-failure
    stop_grace_period: 10s

secrets:
  ca.pem:
    file: ${WINDFARM_SECRETS:-./secrets}/ca.pem
  learner.pem:
    file: ${WINDFARM_SECRETS:-./secrets}/learner.pem
  learner.key:
    file: ${WINDFARM_SECRETS:-./secrets}/learner.key

volumes:
  runs: {}
  boxes: {}
