"""Live views in rerun: the robot and its reference as 3-D body poses, latency stages and tracking error.

`LiveView` (teleop serve --view, vla-serve --view) logs from a per-tick hook of a 50 Hz loop through a
background thread; `WebViewer` serves rerun's web viewer on loopback. (What `lerobot-record
--display_data=true` shows of `omniclone_g1` is `omniclone.collect.display`.)
"""
