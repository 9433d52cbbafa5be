"""One router per resource; joined in :func:`vplus_bridge.app.create_app`."""
