# One image for the world server, the agents and the router.
#   docker build -f deploy/Dockerfile -t swarm-transport .
FROM python:3.11-slim
WORKDIR /app
COPY pyproject.toml README.md ./
COPY robot_agent robot_agent
COPY world_server world_server
COPY tools tools
RUN pip install --no-cache-dir .
ENV PYTHONUNBUFFERED=1
CMD ["swarm", "--help"]
