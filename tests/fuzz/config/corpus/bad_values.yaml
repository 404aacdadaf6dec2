robot_id: "r1"
sensors:
  - name: s
    type: sick
    rate_hz: .nan
    mount: {x_m: 1e400, y_m: -.inf, z_m: 0x10, yaw_deg: "45"}
    sick: {host: "10.0.0.1", port: 70000}
urdf: "robot/demo_manipulator.urdf"
fault_injection: {silence_sensor: nobody}
