"""The actor runtime: actors, supervision, the bus (Zenoh adapter and in-memory), time, outbox."""
