# The `game` binary and the assets on Debian with Mesa's software rasterisers (lavapipe for
# Vulkan, llvmpipe for GL), so that `game demo --headless` renders on any node, GPU or not.
# Batch rendering with it (Kubernetes, Slurm): docs/BATCH.md.
#
#     docker build -t scene-engine .
#     docker run --rm -v "$PWD/frames:/frames" scene-engine
#
# Debian 12 (bookworm) has Mesa 22.3.6, the Mesa the goldens were rendered on.

# The release binary, built where the Rust toolchain is (bevy_ecs 0.20 needs Rust 1.95).
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY engine engine
COPY game game
COPY tests tests
COPY assets assets
RUN cargo build --release --locked -p game

# The image: the binary, the assets and the drivers; no toolchain.
FROM debian:bookworm-slim
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
        mesa-vulkan-drivers libvulkan1 libegl1 libgl1-mesa-dri \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/game /usr/local/bin/game
COPY assets /app/assets
# A user of its own (uid 1000; the Kubernetes Job's fsGroup makes its volume writable), and
# the private runtime folder Mesa asks for.
RUN useradd --uid 1000 --create-home render \
    && mkdir -m 700 /tmp/xdg-render && chown render /tmp/xdg-render
USER render
ENV XDG_RUNTIME_DIR=/tmp/xdg-render WGPU_BACKEND=vulkan
WORKDIR /app
ENTRYPOINT ["game"]
CMD ["demo", "/app/assets/demos/light_kinds.ron", "--headless", "--out", "/frames", "--size", "640x360"]
