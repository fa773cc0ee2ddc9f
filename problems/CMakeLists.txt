# doggy_problems: the batting task, its cost terms and hard constraints, the batting config file,
# task-set files and the random feasible tasks.
add_library(doggy_problems
  src/task.cpp
  src/cost_terms.cpp
  src/batting_problem.cpp
  src/task_set.cpp
  src/random_tasks.cpp)
add_library(doggy::problems ALIAS doggy_problems)
target_include_directories(doggy_problems PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(doggy_problems
  PUBLIC doggy::robot
  PRIVATE fmt::fmt doggy::warnings)  # YAML is read through doggy::robot's yaml_schema.hpp
target_compile_definitions(doggy_problems PRIVATE
  DOGGY_DEFAULT_BATTING_CONFIG_FILE="${CMAKE_CURRENT_SOURCE_DIR}/batting.yaml")

# doggy_ball_task: from a thrown ball (robot/ball) to a batting task — the contact, the impact
# model, the choice of v_d for the rebound to reach a target, the reasons a throw gets no task
# (docs/ball.md).
add_library(doggy_ball_task
  ball_task/src/impact.cpp
  ball_task/src/contact.cpp
  ball_task/src/ball_task.cpp
  ball_task/src/tracked_task.cpp)
add_library(doggy::ball_task ALIAS doggy_ball_task)
target_include_directories(doggy_ball_task PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/ball_task/include)
target_link_libraries(doggy_ball_task
  PUBLIC doggy::problems doggy::ball doggy::perception
  PRIVATE fmt::fmt doggy::warnings)
