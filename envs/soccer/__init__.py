"""The simulated world: physics, referee, cameras, radio, observation and action codecs, the env."""
