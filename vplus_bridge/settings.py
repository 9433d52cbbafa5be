"""Service settings (pydantic-settings, environment prefix ``VPLUS_BRIDGE_``)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Everything the bridge service reads from its environment (or a ``.env`` file)."""

    model_config = SettingsConfigDict(
        env_prefix="VPLUS_BRIDGE_", env_file=".env", extra="ignore", env_ignore_empty=True
    )

    api_token: SecretStr | None = Field(default=None, description="Bearer token required on /v1/* when set")
    allow_insecure_bind: bool = Field(default=False, description="allow a non-loopback bind without a token")
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=1, le=65535)
    database_path: Path = Field(default=Path("vplus-bridge.sqlite3"), description="SQLite file for plans")
    max_body_bytes: int = Field(default=16 * 1024 * 1024, ge=1024)
    max_samples: int = Field(default=200_000, ge=100, description="samples per wrench window")
    controller_latency_s: float = Field(default=0.05, ge=0.0, le=5.0, description="plan to controller")
    cycle_s: float = Field(default=0.016, gt=0.0, le=0.1, description="V+ trajectory cycle")
    max_velocity_m_s: float = Field(default=1.5, gt=0)
    max_acceleration_m_s2: float = Field(default=20.0, gt=0)
    max_angular_velocity_rad_s: float = Field(default=6.0, gt=0)
    max_angular_acceleration_rad_s2: float = Field(default=60.0, gt=0)
    stream_timeout_s: float = Field(default=30.0, gt=0, description="idle WebSocket stream timeout")
    stream_max_s: float = Field(default=30.0, gt=0, description="longest window a stream may collect")
    busy_poll_s: float = Field(
        default=0.0,
        ge=0.0,
        le=86_400.0,
        description="keep the event loop awake this long after any request or stream message, "
        "trading one busy core for the CPU's wake-up latency (0 = off)",
    )
    idle_spin_s: float = Field(
        default=1.0,
        ge=0.0,
        le=86_400.0,
        description="keep every CPU spinning at idle priority (SCHED_IDLE) this long after any "
        "request or stream message, so no CPU sleeps between a stream's chunks (0 = off; Linux "
        "without a CPU quota, else off with a warning unless set explicitly)",
    )
    cells_file: Path | None = Field(default=None, description="JSON {cell_id: cell config} loaded at start")


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    return Settings()
