cairn_add_test(robot_kinematics_test SOURCES kinematics_test.cc LIBS cairn_engine LABELS robot)
