# LiftNav lifter. Build from the repository root: docker build -f services/lifter/Dockerfile .
FROM python:3.11-slim-bookworm
WORKDIR /app
COPY pyproject.toml constraints.txt ./
COPY docker/install.sh docker/install.sh
COPY liftnav liftnav
COPY services services
RUN sh docker/install.sh
USER liftnav
HEALTHCHECK --interval=15s --timeout=5s --start-period=30s --retries=3 CMD ["python", "-m", "liftnav.healthcheck", "lifter"]
CMD ["python", "-m", "services.lifter"]
