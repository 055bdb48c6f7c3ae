"""Drawing and pictures. Heavy libraries (matplotlib, imageio, plotly) are imported only where used.

Modules (each one concept):

* `debug`         -- the live GUI drawing of `armbug run --gui`.
* `camera`        -- CameraSpec (PyBullet's orbit camera), presets, world -> pixel projection.
* `scene`         -- ReplayScene: a DIRECT PyBullet client posed from a recorded trajectory.
* `overlay`       -- the write-up's drawing composited onto rendered frames (Pillow).
* `encode`        -- frames to MP4 (libx264, yuv420p) or GIF with imageio.
* `video`         -- render_trial_video: headless MP4/GIF of a trial.
* `records`       -- TrialRecord (a TrialResult or run folder), BenchData (bench folder or sweep store).
* `shortest_path` -- the analytic shortest path round a ball as a polyline.
* `plots`         -- matplotlib figures of a trial, a bench or sweep, and the three planners.
* `explainer`     -- animated 3-D explainer of the boundary-following geometry.
* `replay`        -- plotly 3-D replay of a trial (link-frame skeleton, trail, obstacle).
* `report`        -- write_html_report: one self-contained offline HTML page.
"""
