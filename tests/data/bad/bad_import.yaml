format: vantage-scenario/1
# The imported file is not N-Quads: `check` reads it as `run` does, and says where.
import:
  - {file: bad_import.nq}
agents:
  - {id: JIDO, kind: robot, pose: {xyz: [-1.0, 0, 0]}}
objects:
  - {id: TABLE, shape: {box: [1.2, 0.8, 0.05]}, pose: {xyz: [0, 0, 0.725]}, movable: false}
