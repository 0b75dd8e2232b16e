# One image for the router, the world server and the agents.
#   docker build -f deploy/Dockerfile -t swarm-transport .
# Offline (no registry, no PyPI; deploy/setup.sh does this with podman):
#   podman build -f deploy/Dockerfile --build-arg BASE=localhost/swarm-base:bookworm \
#       --build-arg PIP_OPTS=--no-index -t swarm-transport .
ARG BASE=python:3.11-slim
FROM ${BASE}
ARG PIP_OPTS=
WORKDIR /app
# Wheels fetched beforehand (deploy/setup.sh: `pip wheel`); empty when PyPI is reachable.
COPY deploy/wheels /wheels
COPY pyproject.toml README.md ./
COPY robot_agent robot_agent
COPY world_server world_server
COPY tools tools
COPY robot_emulator robot_emulator
RUN python3 -m venv /opt/venv \
 && /opt/venv/bin/pip install --no-cache-dir ${PIP_OPTS} --find-links /wheels . \
 && rm -rf /wheels
ENV PATH=/opt/venv/bin:$PATH PYTHONUNBUFFERED=1
CMD ["swarm", "--help"]
