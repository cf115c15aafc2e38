# One image for all three programs: world-sim, agent and launcher.
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bins

FROM debian:bookworm-slim
COPY --from=build /src/target/release/world-sim /src/target/release/agent /src/target/release/launcher /usr/local/bin/
COPY configs /configs
WORKDIR /runs
EXPOSE 7447
