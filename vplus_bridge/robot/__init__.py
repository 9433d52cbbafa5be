"""RX130 kinematics and joint setpoints for the bridge (independent of the emulator's)."""
