# One image for every specrepair service; compose.yaml picks the module to run.
# The apt and pip installs are the same as CI's (.ci/run).
FROM python:3.11-slim-bookworm

COPY .ci/apt-packages.txt /tmp/apt-packages.txt
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        $(grep -v '^#' /tmp/apt-packages.txt) \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md ./
COPY common ./common
COPY services ./services
RUN pip install --no-cache-dir .

# Containers have no GPU: render with OSMesa.
ENV MUJOCO_GL=osmesa \
    PYOPENGL_PLATFORM=osmesa \
    SPECREPAIR_HOME=/data
# compose.yaml runs the services as the uid that owns the stack's credentials (its secrets are
# that user's 0600 files), so the state volume is writable by any uid, like /tmp.
RUN mkdir -p /data && chmod 1777 /data
VOLUME /data
USER nobody
