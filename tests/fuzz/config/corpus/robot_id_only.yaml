robot_id: x
