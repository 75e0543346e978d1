# CPU-only override: no GPU reservations, Open3D on the CPU.
#   docker compose -f docker-compose.yml -f docker-compose.cpu.yml up --build
services:
  mapper:
    environment:
      MAPPER_DEVICE: "CPU:0"
    deploy: !reset {}
  detector:
    deploy: !reset {}
  splatter:
    environment:
      SPLATTER_DEVICE: cpu
    deploy: !reset {}
