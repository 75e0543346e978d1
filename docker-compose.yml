# LiftNav deployed: a Zenoh router and every service as its client.
# Mapper and detector reserve a GPU; on a machine without one add the CPU override:
#   docker compose -f docker-compose.yml -f docker-compose.cpu.yml up --build
# A fleet: one mapper and one lifter per robot (copy both with MAPPER_ROBOT_ID / LIFTER_ROBOT_ID and
# their data paths set to robot2); the detector, planner, navigator and gateway serve every robot.
# Replay a dataset into it (profile "play"), e.g. one written by `liftnav world export demo data/demo`:
#   LIFTNAV_DATASET=./data/demo docker compose --profile play up --build
# The gateway serves only token holders: create its tokens file first (readable by uid 10001):
#   liftnav token new --name operator --scope write   # writes deploy/gateway-tokens.json
# The bus with mutual TLS and an access-control list: add -f docker-compose.secure.yml (see there).
name: liftnav

x-router: &router '["tcp/zenoh:7447"]'
x-gpu: &gpu
  resources:
    reservations:
      devices:
        - driver: nvidia
          count: 1
          capabilities: [gpu]

services:
  zenoh:
    image: eclipse/zenoh:1.10.2
    restart: unless-stopped
    ports:
      - "7447:7447"

  mapper:
    build: {context: ., dockerfile: docker/Dockerfile, args: {SERVICE: mapper}}
    restart: unless-stopped
    depends_on: [zenoh]
    environment:
      MAPPER_ROBOT_ID: robot1
      MAPPER_DEVICE: "CUDA:0"
      MAPPER_ZENOH__MODE: client
      MAPPER_ZENOH__CONNECT: *router
      MAPPER_SNAPSHOT_DIR: /data/mapper-robot1
    volumes:
      - maps:/data
    deploy: *gpu

  detector:
    build: {context: ., dockerfile: docker/Dockerfile, args: {SERVICE: detector}}
    restart: unless-stopped
    depends_on: [zenoh]
    environment:
      DETECTOR_BACKEND: auto  # sim for rendered worlds, the pretrained model (in the image) for cameras
      DETECTOR_ZENOH__MODE: client
      DETECTOR_ZENOH__CONNECT: *router
    deploy: *gpu

  lifter:
    build: {context: ., dockerfile: docker/Dockerfile, args: {SERVICE: lifter}}
    restart: unless-stopped
    depends_on: [zenoh]
    environment:
      LIFTER_ROBOT_ID: robot1
      LIFTER_ZENOH__MODE: client
      LIFTER_ZENOH__CONNECT: *router
      LIFTER_REGISTRY_PATH: /data/registry-robot1.sqlite
    volumes:
      - registry:/data

  planner:
    build: {context: ., dockerfile: docker/Dockerfile, args: {SERVICE: planner}}
    restart: unless-stopped
    depends_on: [zenoh]
    environment:
      PLANNER_ZENOH__MODE: client
      PLANNER_ZENOH__CONNECT: *router

  navigator:  # owns each goal from acceptance to arrival; its records persist
    build: {context: ., dockerfile: docker/Dockerfile, args: {SERVICE: navigator}}
    restart: unless-stopped
    depends_on: [zenoh]
    environment:
      NAVIGATOR_ZENOH__MODE: client
      NAVIGATOR_ZENOH__CONNECT: *router
      NAVIGATOR_GOALS_PATH: /data/goals.sqlite
    volumes:
      - goals:/data

  gateway:
    build: {context: ., dockerfile: docker/Dockerfile, args: {SERVICE: gateway}}
    restart: unless-stopped
    depends_on: [zenoh]
    environment:
      GATEWAY_HOST: 0.0.0.0
      GATEWAY_PORT: "8000"
      GATEWAY_ZENOH__MODE: client
      GATEWAY_ZENOH__CONNECT: *router
      GATEWAY_TOKENS_FILE: /run/secrets/gateway_tokens
    secrets: [gateway_tokens]
    ports:
      - "8000:8000"

  splatter:  # the Gaussian splat (profile "splat"), on the GPU reservation
    profiles: [splat]
    build: {context: ., dockerfile: docker/Dockerfile, args: {SERVICE: splatter}}
    restart: unless-stopped
    depends_on: [zenoh]
    environment:
      SPLATTER_ROBOT_ID: robot1
      SPLATTER_ZENOH__MODE: client
      SPLATTER_ZENOH__CONNECT: *router
      SPLATTER_SNAPSHOT_PATH: /data/splat-robot1.ply
    volumes:
      - maps:/data
    deploy: *gpu

  ros2bridge:  # a robot that runs ROS 2 (profile "ros2"): set its router and topics, see the README
    profiles: [ros2]
    build: {context: ., dockerfile: docker/Dockerfile, args: {SERVICE: ros2bridge}}
    restart: unless-stopped
    depends_on: [zenoh]
    environment:
      ROS2BRIDGE_ROBOT_ID: robot1
      ROS2BRIDGE_ZENOH__MODE: client
      ROS2BRIDGE_ZENOH__CONNECT: *router
      ROS2BRIDGE_ROS_ZENOH__MODE: client
      ROS2BRIDGE_ROS_ZENOH__CONNECT: '["tcp/robot1.local:7447"]'  # the robot's own Zenoh router
      ROS2BRIDGE_MODE: rmw_zenoh

  player:
    profiles: [play]
    build: {context: ., dockerfile: docker/Dockerfile, args: {SERVICE: gateway}}  # the player uses the gateway's image
    depends_on: [mapper, detector, lifter]
    volumes:
      - ${LIFTNAV_DATASET:-./data/demo}:/dataset:ro
    command: ["liftnav", "play", "/dataset", "--robot", "robot1", "--mode", "client", "--connect", "tcp/zenoh:7447"]

volumes:
  maps: {}
  registry: {}
  goals: {}

secrets:
  gateway_tokens:
    file: ./deploy/gateway-tokens.json
