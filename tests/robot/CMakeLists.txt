cairn_add_test(robot_kinematics_test SOURCES kinematics_test.cc LIBS cairn_engine LABELS robot)
cairn_add_test(robot_cli_test SOURCES cli_robot_test.cc LIBS cairn_engine LABELS robot)
add_dependencies(robot_cli_test cairn)
