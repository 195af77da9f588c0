# The specrepair stack as containers: one per service, all from one image, meeting at the
# official Zenoh router. Only the router's port is published, and only on 127.0.0.1.
name: specrepair

x-service: &service
  build:
    context: .
    dockerfile: Dockerfile
  image: specrepair:0.1.0
  environment:
    SPECREPAIR_ZENOH_CONNECT: tcp/router:7447
  depends_on:
    - router
  restart: unless-stopped
  volumes:
    - specrepair-data:/data

services:
  router:
    image: eclipse/zenoh:1.10.2
    command: ["--no-multicast-scouting", "--listen", "tcp/0.0.0.0:7447"]
    ports:
      - "127.0.0.1:7447:7447"
    restart: unless-stopped

  grounder:
    <<: *service
    command: ["python", "-m", "services.grounder"]

  synth:
    <<: *service
    command: ["python", "-m", "services.synth"]

  dialog:
    <<: *service
    command: ["python", "-m", "services.dialog"]

  perception:
    <<: *service
    command: ["python", "-m", "services.perception"]

  robot:
    <<: *service
    command: ["python", "-m", "services.robot"]

volumes:
  specrepair-data:
