"""HTTP/WebSocket layer of the bridge: schemas, dependencies, routers."""
