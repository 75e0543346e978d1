# The bus secured: Zenoh with mutual TLS and an access-control list. Every service joins the router
# with its own certificate (its common name is the service's name) and the router lets each one
# publish, subscribe, serve and query only its own keys (liftnav/bus_acl.py); plain TCP is refused.
#   deploy/zenoh/make-certs.sh                       # once: CA, router and service certificates
#   docker compose -f docker-compose.yml -f docker-compose.secure.yml up --build
# deploy/zenoh/router.json5 is `liftnav bus router-config` output; regenerate it after changing the ACL.
# Each container mounts its own key only.
x-router: &router '["tls/zenoh:7447"]'

services:
  zenoh:
    command: ["--config", "/etc/zenoh/router.json5"]
    volumes:
      - ./deploy/zenoh/router.json5:/etc/zenoh/router.json5:ro
      - ./deploy/zenoh/certs/ca.pem:/etc/zenoh/certs/ca.pem:ro
      - ./deploy/zenoh/certs/router.pem:/etc/zenoh/certs/router.pem:ro
      - ./deploy/zenoh/certs/router-key.pem:/etc/zenoh/certs/router-key.pem:ro

  mapper:
    environment:
      MAPPER_ZENOH__CONNECT: *router
      MAPPER_ZENOH__TLS_ROOT_CA_CERTIFICATE: /certs/ca.pem
      MAPPER_ZENOH__TLS_CERTIFICATE: /certs/mapper.pem
      MAPPER_ZENOH__TLS_PRIVATE_KEY: /certs/mapper-key.pem
    volumes:
      - ./deploy/zenoh/certs/ca.pem:/certs/ca.pem:ro
      - ./deploy/zenoh/certs/mapper.pem:/certs/mapper.pem:ro
      - ./deploy/zenoh/certs/mapper-key.pem:/certs/mapper-key.pem:ro

  detector:
    environment:
      DETECTOR_ZENOH__CONNECT: *router
      DETECTOR_ZENOH__TLS_ROOT_CA_CERTIFICATE: /certs/ca.pem
      DETECTOR_ZENOH__TLS_CERTIFICATE: /certs/detector.pem
      DETECTOR_ZENOH__TLS_PRIVATE_KEY: /certs/detector-key.pem
    volumes:
      - ./deploy/zenoh/certs/ca.pem:/certs/ca.pem:ro
      - ./deploy/zenoh/certs/detector.pem:/certs/detector.pem:ro
      - ./deploy/zenoh/certs/detector-key.pem:/certs/detector-key.pem:ro

  lifter:
    environment:
      LIFTER_ZENOH__CONNECT: *router
      LIFTER_ZENOH__TLS_ROOT_CA_CERTIFICATE: /certs/ca.pem
      LIFTER_ZENOH__TLS_CERTIFICATE: /certs/lifter.pem
      LIFTER_ZENOH__TLS_PRIVATE_KEY: /certs/lifter-key.pem
    volumes:
      - ./deploy/zenoh/certs/ca.pem:/certs/ca.pem:ro
      - ./deploy/zenoh/certs/lifter.pem:/certs/lifter.pem:ro
      - ./deploy/zenoh/certs/lifter-key.pem:/certs/lifter-key.pem:ro

  planner:
    environment:
      PLANNER_ZENOH__CONNECT: *router
      PLANNER_ZENOH__TLS_ROOT_CA_CERTIFICATE: /certs/ca.pem
      PLANNER_ZENOH__TLS_CERTIFICATE: /certs/planner.pem
      PLANNER_ZENOH__TLS_PRIVATE_KEY: /certs/planner-key.pem
    volumes:
      - ./deploy/zenoh/certs/ca.pem:/certs/ca.pem:ro
      - ./deploy/zenoh/certs/planner.pem:/certs/planner.pem:ro
      - ./deploy/zenoh/certs/planner-key.pem:/certs/planner-key.pem:ro

  navigator:
    environment:
      NAVIGATOR_ZENOH__CONNECT: *router
      NAVIGATOR_ZENOH__TLS_ROOT_CA_CERTIFICATE: /certs/ca.pem
      NAVIGATOR_ZENOH__TLS_CERTIFICATE: /certs/navigator.pem
      NAVIGATOR_ZENOH__TLS_PRIVATE_KEY: /certs/navigator-key.pem
    volumes:
      - ./deploy/zenoh/certs/ca.pem:/certs/ca.pem:ro
      - ./deploy/zenoh/certs/navigator.pem:/certs/navigator.pem:ro
      - ./deploy/zenoh/certs/navigator-key.pem:/certs/navigator-key.pem:ro

  gateway:
    environment:
      GATEWAY_ZENOH__CONNECT: *router
      GATEWAY_ZENOH__TLS_ROOT_CA_CERTIFICATE: /certs/ca.pem
      GATEWAY_ZENOH__TLS_CERTIFICATE: /certs/gateway.pem
      GATEWAY_ZENOH__TLS_PRIVATE_KEY: /certs/gateway-key.pem
    volumes:
      - ./deploy/zenoh/certs/ca.pem:/certs/ca.pem:ro
      - ./deploy/zenoh/certs/gateway.pem:/certs/gateway.pem:ro
      - ./deploy/zenoh/certs/gateway-key.pem:/certs/gateway-key.pem:ro

  splatter:
    environment:
      SPLATTER_ZENOH__CONNECT: *router
      SPLATTER_ZENOH__TLS_ROOT_CA_CERTIFICATE: /certs/ca.pem
      SPLATTER_ZENOH__TLS_CERTIFICATE: /certs/splatter.pem
      SPLATTER_ZENOH__TLS_PRIVATE_KEY: /certs/splatter-key.pem
    volumes:
      - ./deploy/zenoh/certs/ca.pem:/certs/ca.pem:ro
      - ./deploy/zenoh/certs/splatter.pem:/certs/splatter.pem:ro
      - ./deploy/zenoh/certs/splatter-key.pem:/certs/splatter-key.pem:ro

  ros2bridge:
    environment:
      ROS2BRIDGE_ZENOH__CONNECT: *router
      ROS2BRIDGE_ZENOH__TLS_ROOT_CA_CERTIFICATE: /certs/ca.pem
      ROS2BRIDGE_ZENOH__TLS_CERTIFICATE: /certs/ros2bridge.pem
      ROS2BRIDGE_ZENOH__TLS_PRIVATE_KEY: /certs/ros2bridge-key.pem
    volumes:
      - ./deploy/zenoh/certs/ca.pem:/certs/ca.pem:ro
      - ./deploy/zenoh/certs/ros2bridge.pem:/certs/ros2bridge.pem:ro
      - ./deploy/zenoh/certs/ros2bridge-key.pem:/certs/ros2bridge-key.pem:ro

  player:
    command: ["liftnav", "play", "/dataset", "--robot", "robot1", "--mode", "client",
              "--connect", "tls/zenoh:7447", "--tls-dir", "/certs", "--tls-name", "player"]
    volumes:
      - ./deploy/zenoh/certs/ca.pem:/certs/ca.pem:ro
      - ./deploy/zenoh/certs/player.pem:/certs/player.pem:ro
      - ./deploy/zenoh/certs/player-key.pem:/certs/player-key.pem:ro
