//! Speech-to-text engines: the offline default and an OpenAI-compatible HTTP engine.
