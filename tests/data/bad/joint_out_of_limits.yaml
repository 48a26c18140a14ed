format: vantage-scenario/1
agents:
  - id: JIDO
    kind: robot
    pose: {xyz: [0, 0, 0]}
    urdf: ../../../examples/robots/panda/panda_arm.urdf
    joints: {panda_joint1: 10, panda_joint4: 20}
