robot_id: "a"
robot_id: "b"
sensors: 5
unknown_key: {a: [1, 2, {b: c}]}
