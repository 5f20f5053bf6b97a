# lumel on Debian 12 with lavapipe (software Vulkan), so a node without a GPU still
# bakes (`--backend auto` picks the cpu baker or lavapipe there).
#   docker build -f deploy/Dockerfile -t lumel .
FROM rust:1-bookworm AS build
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libshaderc-dev glslang-dev spirv-tools libvulkan-dev && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cargo build --release --bin lumel

FROM debian:bookworm-slim
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      mesa-vulkan-drivers libvulkan1 && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/lumel /usr/local/bin/lumel
# GPU nodes: run with the NVIDIA Container Toolkit (docker --gpus all, or a Kubernetes
# RuntimeClass "nvidia" with nvidia.com/gpu limits) and
# NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility, which mounts the driver's Vulkan
# ICD; `lumel devices` then lists the GPU beside lavapipe and auto prefers it.
ENV NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility
ENTRYPOINT ["lumel"]
