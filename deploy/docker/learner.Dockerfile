# The learner image: the `learner` binary with the libtorch libraries it links (CPU: libtorch_cpu,
# libc10, libgomp and the two CUDA runtime libraries libtorch_cpu needs, from the lean PyTorch
# wheel's torch/lib) on Debian bookworm, and the `actor` binary for `--local-actors` (studies run
# their actors in the learner's pod). Built by deploy/build-images.sh from the build context
# (bin/, lib/); `WINDFARM_TORCH=cuda deploy/build-images.sh` puts the CUDA libtorch and its
# NVIDIA libraries into lib/ instead (run with `--gpus all`, NVIDIA container toolkit).
#
# Run folders go to /runs (mount a volume); the token comes from WINDFARM_TOKEN.
ARG BASE=debian:bookworm-slim
FROM ${BASE}
COPY lib/ /opt/libtorch/lib/
COPY bin/learner bin/actor /usr/local/bin/
RUN mkdir -p /runs && chown 10001:10001 /runs
USER 10001:10001
# NO_COLOR: plain log lines for `docker logs` and `kubectl logs`.
ENV HOME=/tmp \
    NO_COLOR=1 \
    LD_LIBRARY_PATH=/opt/libtorch/lib
WORKDIR /runs
EXPOSE 50051 9100
# Healthy while the gRPC port accepts connections (bash's /dev/tcp: no extra tool in the image).
HEALTHCHECK --interval=15s --timeout=5s --start-period=20s --retries=3 \
    CMD ["bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/50051"]
# SIGTERM writes a stop checkpoint and exits 0 within seconds; `--resume-existing` continues it.
STOPSIGNAL SIGTERM
ENTRYPOINT ["learner"]
CMD ["train", "--listen", "0.0.0.0:50051", "--runs-dir", "/runs", "--metrics-listen", "0.0.0.0:9100", "--resume-existing"]
