# RGBDS-SLAM on Debian 12. Build from the repository root:
#   docker build -f docker/Dockerfile -t rgbds-slam .
#   docker run --rm -v "$PWD/out:/src/out" rgbds-slam bash tools/demo.sh
# The image installs its packages with the same script as the README's commands.
FROM debian:bookworm

WORKDIR /src
COPY tools/install_deps.sh tools/install_deps.sh
RUN bash tools/install_deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
# Portable binary: no -march=native inside an image that may run on another CPU.
RUN bash tools/build.sh -DRGBDS_NATIVE=OFF
ENV PATH="/src/build:${PATH}"
CMD ["rgbds_slam", "--help"]
