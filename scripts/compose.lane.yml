# Override for scripts/compose-lane.sh: the pre-built image, host networking, loopback only.
services:
  emulator:
    image: localhost/vplus-bridge:lane
    network_mode: host
    command: ["vplus-emulator", "serve", "--host", "127.0.0.1", "--port", "18100"]
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:18100/healthz', timeout=2)"]
  bridge:
    image: localhost/vplus-bridge:lane
    network_mode: host
    command: ["vplus-bridge", "serve", "--host", "127.0.0.1", "--port", "18000"]
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:18000/healthz', timeout=2)"]
  e2e:
    image: localhost/vplus-bridge:lane
    network_mode: host
    environment:
      VPLUS_E2E_EMULATOR_URL: http://127.0.0.1:18100
      VPLUS_E2E_BRIDGE_URL: http://127.0.0.1:18000
