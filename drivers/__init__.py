"""The only code that talks to vehicles, and the simulated vehicles it talks to.

- `ltlswarm.drivers.base`: the async `Driver` interface, `Site`, `VehicleState`, `Outcome`.
- `ltlswarm.drivers.config.make_driver(config)`: a driver from a config dict; `spawn_sitl`,
  `spawn_quadruped_sim` start the simulators as processes.
- `ltlswarm.drivers.mavlink_driver.MavlinkDriver` (pymavlink), `ltlswarm.drivers.quadruped.driver.
  QuadrupedDriver` (TCP bridge), `ltlswarm.drivers.kinematic.KinematicDriver` (in process).
- `ltlswarm.drivers.sitl.server.SitlServer` (ArduPilot-like copter/rover),
  `ltlswarm.drivers.quadruped.server.QuadrupedServer`: simulators, usable in process
  (`await server.start()`).
- `ltlswarm.drivers.fleet.start_fleet(robots, origin=, speedup=)`: one simulator per robot in
  process, with `make_driver` configs.
- `ltlswarm.drivers.primitives`: the domain's skills as per-platform action sequences with
  durations.
- `ltlswarm.drivers.llm`: the I/O of subtask generation: HTTP clients for Ollama and
  OpenAI-compatible LLM servers, the sentence-transformers retriever, asyncio-wired scheme
  generators, a scripted fake LLM server (docs/subtasks.md).

See docs/drivers.md. Submodules are imported on demand (pymavlink is not loaded by
`import ltlswarm.drivers`).
"""
