"""The cell, the job and the calibration in a 3-D scene: one self-contained HTML page that
opens from disk in any browser (`robline view`).

`scene`: the cell as the database holds it at a revision (the robot from its URDF, tools,
boards, fixtures, parts, frames) and what calibration changed; `motion`: a run's motion on
a timeline (steps, picks, places, touches, held parts); `page`: the page, three.js
vendored (`vendor/`, built by `viewer/build.sh` from the npm registry) and `viewer.js`.
Nothing here reads the virtual cell's truth.
"""
