# syntax=docker/dockerfile:1
# Build: the same `cargo build --release --locked` CI runs natively.
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY src ./src
COPY benches ./benches
# A workspace member: cargo loads its manifest even when building the service alone.
COPY eval/Cargo.toml ./eval/Cargo.toml
COPY eval/src ./eval/src
RUN cargo build --release --locked --bin plantbranch

# Run: distroless with glibc and libgcc, non-root, nothing but the binary.
FROM gcr.io/distroless/cc-debian12:nonroot
COPY --from=build /src/target/release/plantbranch /usr/local/bin/plantbranch
USER 65532:65532
EXPOSE 8080
ENV PLANTBRANCH_ADDR=0.0.0.0:8080 \
    PLANTBRANCH_LOG_FORMAT=json
HEALTHCHECK --interval=15s --timeout=3s --start-period=5s --retries=3 \
    CMD ["/usr/local/bin/plantbranch", "healthcheck"]
ENTRYPOINT ["/usr/local/bin/plantbranch"]
CMD ["serve"]
