"""Drawing and pictures. Heavy libraries (matplotlib, imageio, plotly) are imported only where used.

Modules (each one concept):

* `debug`         -- the live GUI drawing of `armbug run --gui`.
* `camera`        -- CameraSpec (PyBullet's orbit camera), presets, world -> pixel projection.
* `scene`         -- ReplayScene: a DIRECT PyBullet client posed from a recorded trajectory.
* `overlay`       -- the write-up's drawing composited onto rendered frames (Pillow).
* `encode`        -- frames to MP4 (libx264, yuv420p) or GIF with imageio.
* `video`         -- render_trial_video: headless MP4/GIF of a trial.
* `records`       -- TrialRecord (from any TrialResultLike or a run folder), BenchData (bench folder
                     or sweep store). Viz reads records; it never runs a trial.
* `shortest_path` -- the analytic shortest path round a ball as a polyline.
* `figures`       -- the plots' shared style (formats, DPI, colours) and saving a figure.
* `plots_trial`   -- matplotlib figures of one trial (path3d, clearance, modes, joint_speeds).
* `plots_bench`   -- matplotlib figures of a bench or sweep (success rates, path ratios, clearances).
* `plots_compare` -- several planners' clearances on one scenario, from records handed in.
* `plots`         -- the facade: every plot function above, and `plot_path` (`armbug plot`).
* `explainer`     -- animated 3-D explainer of the boundary-following geometry.
* `replay`        -- plotly 3-D replay of a trial (link-frame skeleton, trail, obstacle).
* `report`        -- write_html_report: one self-contained offline HTML page.
"""
