"""The command-line tools of rover_gym (installed as console scripts)."""
