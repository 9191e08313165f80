"""The only code that talks to vehicles, and the simulated vehicles it talks to.

- `drivers.base`: the async `Driver` interface, `Site`, `VehicleState`, `Outcome`.
- `drivers.config.make_driver(config)`: a driver from a config dict; `spawn_sitl`,
  `spawn_quadruped_sim` start the simulators as processes.
- `drivers.mavlink_driver.MavlinkDriver` (pymavlink), `drivers.quadruped.driver.
  QuadrupedDriver` (TCP bridge), `drivers.kinematic.KinematicDriver` (in process).
- `drivers.sitl.server.SitlServer` (ArduPilot-like copter/rover), `drivers.quadruped.
  server.QuadrupedServer`: simulators, usable in process (`await server.start()`).
- `drivers.fleet.start_fleet(robots, origin=, speedup=)`: one simulator per robot in
  process, with `make_driver` configs.
- `drivers.primitives`: table-S2 skills as per-platform action sequences with durations.

See docs/drivers.md. Submodules are imported on demand (pymavlink is not loaded by
`import drivers`).
"""
