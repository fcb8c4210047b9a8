//! What every CAIR-rs HTTP service shares: the JSON error shape, health route, tracing set-up, graceful shutdown.
