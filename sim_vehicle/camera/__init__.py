"""The emulated thermal camera (`sim-vehicle --camera`): a MAVLink camera component per vehicle
(`service`), the plant's ground truth (`truth`, `plant_io`), the radiometric renderer
(`render`), the image store and its HTTP server (`images`, `http`), wired by `setup`.
The camera model and presets are `spec`. See docs/CONTRACTS.md section 4."""
