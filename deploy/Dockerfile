# The hymesh CLI for deploy/k8s-indexed-job.yaml: docker build -f deploy/Dockerfile -t hymesh:0.1.0 .
# Built without the GPU backend (no Vulkan in the container; the output is the same bytes).
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --no-default-features --bin hymesh

FROM debian:bookworm-slim
COPY --from=build /src/target/release/hymesh /usr/local/bin/hymesh
ENTRYPOINT ["hymesh"]
