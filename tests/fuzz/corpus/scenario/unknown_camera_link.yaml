format: vantage-scenario/1
agents:
  - id: JIDO
    kind: robot
    pose: {xyz: [0, 0, 0]}
    urdf: ../../../examples/robots/panda/panda_arm.urdf
    camera:
      link: panda_head
