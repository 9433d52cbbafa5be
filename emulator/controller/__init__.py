"""The emulated Adept V+ controller: RX130 kinematics, trajectory generator, V+ interpreter."""
