"""What a run leaves behind: the tick log as CSV and MCAP (record), the Foxglove scene
(foxglove), the overlays drawn in both the scene and the renders (overlays)."""
