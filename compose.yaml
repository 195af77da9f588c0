# The specrepair stack as containers: one per service, all from one image, meeting at the
# official Zenoh router. Only the router's and the web page's ports are published, and only on
# 127.0.0.1.
#
# Trust: every container authenticates with its own Zenoh user and password, mounted as a Docker
# secret from the stack's credentials directory (no container mounts another's), and the router
# enforces the same access-control rules as `specrepair router`; each service keeps its state
# (/data: the dialog's session store, the robot's recordings) in a volume of its own, so that
# no container can read or change another's. Make the credentials first, on the host:
#
#     specrepair credentials        # or any `specrepair up`; prints the directory
#
# The directory is $SPECREPAIR_AUTH_DIR, else $SPECREPAIR_HOME/auth, else
# ~/.local/state/specrepair/auth. Its files are 0600 and owned by you, so the service containers
# run as your uid and gid (set SPECREPAIR_UID and SPECREPAIR_GID if they are not 1000).
# The router reads compose-router.json5, the router config generated beside the credentials.
name: specrepair

x-environment: &environment
  SPECREPAIR_ZENOH_CONNECT: tcp/router:7447
  SPECREPAIR_AUTH_DIR: /run/secrets

x-service: &service
  build:
    context: .
    dockerfile: Dockerfile
  image: specrepair:0.1.0
  environment: *environment
  user: "${SPECREPAIR_UID:-1000}:${SPECREPAIR_GID:-1000}"
  depends_on:
    - router
  restart: unless-stopped

services:
  router:
    image: eclipse/zenoh:1.10.2
    command: ["--config", "/run/secrets/specrepair-router.json5"]
    secrets:
      - {source: specrepair-router, target: specrepair-router.json5}
      - specrepair-users
    ports:
      - "127.0.0.1:7447:7447"
    restart: unless-stopped

  grounder:
    <<: *service
    # a worker whose id is its container's (so that --scale grounder=N gives N ids)
    command: ["python", "-m", "services.grounder", "--worker", "auto"]
    secrets:
      - {source: specrepair-grounder, target: grounder.json}
    volumes:
      - grounder-data:/data

  synth:
    <<: *service
    command: ["python", "-m", "services.synth", "--worker", "auto"]
    secrets:
      - {source: specrepair-synth, target: synth.json}
    volumes:
      - synth-data:/data

  dialog:
    <<: *service
    command: ["python", "-m", "services.dialog"]
    secrets:
      - {source: specrepair-dialog, target: dialog.json}
    volumes:
      - dialog-data:/data

  # One cell per robot (docs/keys.md#cells): its robot and its perception, each a container
  # with the cell's id (SPECREPAIR_CELL) and the cell's own Zenoh users (c1's are robot and
  # perception, c2's robot-c2 and perception-c2, as `specrepair up --cells 2` starts them): the
  # router lets each use its own cell's keys only. Another robot: copy a pair with c3.
  robot-c1:
    <<: *service
    command: ["python", "-m", "services.robot"]
    environment: {<<: *environment, SPECREPAIR_CELL: c1}
    secrets:
      - {source: specrepair-robot, target: robot.json}
    volumes:
      - robot-c1-data:/data

  perception-c1:
    <<: *service
    command: ["python", "-m", "services.perception"]
    environment: {<<: *environment, SPECREPAIR_CELL: c1}
    secrets:
      - {source: specrepair-perception, target: perception.json}
    volumes:
      - perception-c1-data:/data

  robot-c2:
    <<: *service
    command: ["python", "-m", "services.robot"]
    environment: {<<: *environment, SPECREPAIR_CELL: c2}
    secrets:
      - {source: specrepair-robot-c2, target: robot-c2.json}
    volumes:
      - robot-c2-data:/data

  perception-c2:
    <<: *service
    command: ["python", "-m", "services.perception"]
    environment: {<<: *environment, SPECREPAIR_CELL: c2}
    secrets:
      - {source: specrepair-perception-c2, target: perception-c2.json}
    volumes:
      - perception-c2-data:/data

  # The web page (`specrepair web`, docs/web.md). A container listens beyond its own loopback,
  # so the page serves only HTTPS with a login: put a certificate and its key beside the
  # credentials as web-cert.pem and web-key.pem (or in $SPECREPAIR_WEB_TLS_DIR), add a login
  # into its volume once with
  #     docker compose run --rm web python -m services.cli web --add-user NAME
  # and open https://127.0.0.1:8443 (until there is a login it says so and stops).
  web:
    <<: *service
    command: ["python", "-m", "services.cli", "web", "--listen", "0.0.0.0:8080",
              "--tls-cert", "/run/secrets/web-cert.pem", "--tls-key", "/run/secrets/web-key.pem"]
    secrets:
      - {source: specrepair-web, target: web.json}
      - {source: specrepair-web-cert, target: web-cert.pem}
      - {source: specrepair-web-key, target: web-key.pem}
    volumes:
      - web-data:/data
    ports:
      - "127.0.0.1:8443:8080"

secrets:
  specrepair-router:
    file: ${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}/compose-router.json5
  specrepair-users:
    file: ${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}/users.txt
  specrepair-grounder:
    file: ${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}/grounder.json
  specrepair-synth:
    file: ${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}/synth.json
  specrepair-dialog:
    file: ${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}/dialog.json
  specrepair-perception:
    file: ${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}/perception.json
  specrepair-robot:
    file: ${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}/robot.json
  specrepair-perception-c2:
    file: ${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}/perception-c2.json
  specrepair-robot-c2:
    file: ${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}/robot-c2.json
  specrepair-web:
    file: ${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}/web.json
  specrepair-web-cert:
    file: ${SPECREPAIR_WEB_TLS_DIR:-${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}}/web-cert.pem
  specrepair-web-key:
    file: ${SPECREPAIR_WEB_TLS_DIR:-${SPECREPAIR_AUTH_DIR:-${SPECREPAIR_HOME:-${HOME}/.local/state/specrepair}/auth}}/web-key.pem

volumes:
  grounder-data:
  synth-data:
  dialog-data:
  perception-c1-data:
  robot-c1-data:
  perception-c2-data:
  robot-c2-data:
  web-data:
