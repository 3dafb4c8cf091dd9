# boxdem in a container: Debian 12, the same install script as a bare machine
# (deploy/install-deps.sh), a Release build, and a runtime image with the binary and the Slurm
# client commands (for `boxdem serve --executor slurm` on a head node that talks to slurmctld;
# mount /etc/slurm and the munge socket from the host for that).
#
# NOTE: this file has not been built where it was written (a docker client but no daemon); the
# commands are those deploy/test.sh runs on Debian 12.
#
#   docker build -f deploy/container/Dockerfile -t boxdem .
#   docker run --rm -p 8080:8080 -v boxdem-data:/srv/boxdem boxdem            # serve, local
#   docker run --rm -v boxdem-data:/srv/boxdem boxdem worker --data /srv/boxdem  # a worker
FROM debian:12 AS build
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
COPY deploy/install-deps.sh deploy/install-deps.sh
RUN deploy/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DBOXDEM_TESTS=OFF -DBOXDEM_BENCH=OFF \
 && cmake --build build -j "$(nproc)" --target boxdem

FROM debian:12
ENV DEBIAN_FRONTEND=noninteractive
# OpenMP threads sleep while they wait, so a job beside other work keeps its time slices
# (README.md, "What a run costs").
ENV OMP_WAIT_POLICY=passive
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends libhdf5-103-1 libsqlite3-0 libgomp1 libcpp-httplib0.11 libssl3 \
      ca-certificates curl jq slurm-client munge \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --home-dir /var/lib/boxdem --create-home boxdem \
 && mkdir -p /srv/boxdem && chown boxdem:boxdem /srv/boxdem
COPY --from=build /src/build/service/boxdem /opt/boxdem/bin/boxdem
COPY deploy/slurm /opt/boxdem/share/slurm
USER boxdem
VOLUME ["/srv/boxdem"]
EXPOSE 8080
ENTRYPOINT ["/opt/boxdem/bin/boxdem"]
# The database on the container's own disk, the data on the volume. Binding 0.0.0.0 needs a
# users' token: mount one and add --token-file /run/secrets/boxdem-token.
CMD ["serve", "--bind", "0.0.0.0", "--port", "8080", "--data", "/srv/boxdem", \
     "--db", "/var/lib/boxdem/boxdem.db", "--token-file", "/run/secrets/boxdem-token"]
