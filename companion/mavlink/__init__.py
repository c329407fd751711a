"""MAVLink link, commands and vehicle state for the companion."""
