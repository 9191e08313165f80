"""ltlswarm: LTL-verified task planning for large heterogeneous robot swarms over Zenoh.

The repository root is this package; its subpackages are the layers, each importing only
the ones before it: `protocols` (messages, keys, protocol tables) <- `planners` (pure
algorithms and the sans-IO cloud and edge cores) <- `drivers` (vehicles, simulators, LLM
clients) <- `actors` (asyncio shells, the Zenoh bus adapter, deployment) <- `tools` (the
`ltlswarm` command line, benches, reports). docs/architecture.md draws the layout.
"""

__version__ = "0.1.0"
