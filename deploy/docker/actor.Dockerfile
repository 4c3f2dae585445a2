# The actor image: the `actor` binary (physics and worker; no libtorch) on Debian bookworm.
# Built by deploy/build-images.sh from a prebuilt binary in the build context (bin/actor).
#
# Configuration by environment: WINDFARM_LEARNER (the learner's address), WINDFARM_TLS_CA (the CA
# file that signed the learner's certificate; TLS on when set), WINDFARM_TOKEN (bearer token),
# WINDFARM_BOX_CACHE (turbulence boxes; mount a volume shared by the actors of a host there).
ARG BASE=debian:bookworm-slim
FROM ${BASE}
COPY bin/actor /usr/local/bin/actor
RUN mkdir -p /cache/boxes && chown -R 10001:10001 /cache
USER 10001:10001
# NO_COLOR: plain log lines for `docker logs` and `kubectl logs`.
ENV HOME=/tmp \
    NO_COLOR=1 \
    WINDFARM_BOX_CACHE=/cache/boxes \
    WINDFARM_LEARNER=http://learner:50051
# Healthy while this actor's address, CA and token reach the learner.
HEALTHCHECK --interval=30s --timeout=10s --start-period=30s --retries=3 \
    CMD ["actor", "status"]
# SIGTERM abandons the episode in hand (its lease is re-issued) and exits 0 within 4 s.
STOPSIGNAL SIGTERM
ENTRYPOINT ["actor"]
CMD ["work", "--envs", "1"]
