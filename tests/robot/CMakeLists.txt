cairn_add_test(robot_kinematics_test SOURCES kinematics_test.cc LIBS cairn_engine LABELS robot)
cairn_add_test(robot_cli_test SOURCES cli_robot_test.cc LIBS cairn_engine LABELS robot)
add_dependencies(robot_cli_test cairn)
cairn_add_test(robot_collision_test SOURCES collision_test.cc LIBS cairn_engine LABELS robot)
cairn_add_test(robot_grasp_test SOURCES grasp_test.cc LIBS cairn_engine LABELS robot)
cairn_add_test(robot_motion_test SOURCES motion_test.cc LIBS cairn_engine LABELS robot)
cairn_add_test(robot_placement_motion_test SOURCES placement_motion_test.cc LIBS cairn_engine LABELS robot)
cairn_add_test(robot_camera_view_test SOURCES camera_view_test.cc LIBS cairn_engine LABELS robot)
cairn_add_test(robot_sim_arm_test SOURCES sim_arm_test.cc LIBS cairn_engine LABELS robot)
cairn_add_test(robot_ur_emulator_test SOURCES ur_emulator_test.cc LIBS cairn_ur LABELS robot)
# UR's own RTDE client (Python, tests/robot/ur_rtde_client, unchanged) against
# `cairn robot emulate`: a real client of the controller must work with it.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME robot_ur_rtde_client_test
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/ur_rtde_client_test.py
                 $<TARGET_FILE:cairn> ${CMAKE_CURRENT_BINARY_DIR}/ur-rtde-client-test)
set_tests_properties(robot_ur_rtde_client_test PROPERTIES LABELS robot TIMEOUT 120)
cairn_add_test(robot_ur_execute_cli_test SOURCES ur_execute_cli_test.cc LIBS cairn_engine LABELS robot)
add_dependencies(robot_ur_execute_cli_test cairn)
