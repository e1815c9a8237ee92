"""What the game controller tells every robot: the game states and the team names."""

GAME_STATES = ("initial", "ready", "set", "playing", "finished")
TEAMS = ("red", "blue")
