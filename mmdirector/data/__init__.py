"""Episodes on disk (.npz, see docs/data_format.md) and the replay buffer."""
