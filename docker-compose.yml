# vplus-bridge: the bridge, the emulated cell and an end-to-end runner.
#   docker compose up --build            # bridge on :8000, emulator on :8100
#   docker compose run --rm e2e          # the end-to-end tests against both, by service name
services:
  emulator:
    build: .
    image: vplus-bridge:latest
    command: ["vplus-emulator", "serve", "--host", "0.0.0.0", "--port", "8100"]
    environment:
      VPLUS_EMULATOR_REALTIME: ${VPLUS_EMULATOR_REALTIME:-}
    ports:
      - "127.0.0.1:8100:8100"
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8100/healthz', timeout=2)"]
      interval: 2s
      timeout: 3s
      retries: 30

  bridge:
    build: .
    image: vplus-bridge:latest
    command: ["vplus-bridge", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      VPLUS_BRIDGE_API_TOKEN: ${VPLUS_BRIDGE_API_TOKEN:-change-me}
      VPLUS_BRIDGE_DATABASE_PATH: /data/vplus-bridge.sqlite3
      VPLUS_BRIDGE_CONTROLLER_LATENCY_S: ${VPLUS_BRIDGE_CONTROLLER_LATENCY_S:-0.05}
      VPLUS_BRIDGE_BUSY_POLL_S: ${VPLUS_BRIDGE_BUSY_POLL_S:-}
      VPLUS_BRIDGE_IDLE_SPIN_S: ${VPLUS_BRIDGE_IDLE_SPIN_S:-}
    ports:
      - "127.0.0.1:8000:8000"
    volumes:
      - bridge-data:/data
    depends_on:
      emulator:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2)"]
      interval: 2s
      timeout: 3s
      retries: 30

  e2e:
    build: .
    image: vplus-bridge:latest
    command: ["python", "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_e2e.py"]
    environment:
      VPLUS_E2E_EMULATOR_URL: http://emulator:8100
      VPLUS_E2E_BRIDGE_URL: http://bridge:8000
      VPLUS_E2E_TOKEN: ${VPLUS_BRIDGE_API_TOKEN:-change-me}
      VPLUS_E2E_WAIT_S: "120"
    depends_on:
      emulator:
        condition: service_healthy
      bridge:
        condition: service_healthy
    profiles: ["test"]

volumes:
  bridge-data:
