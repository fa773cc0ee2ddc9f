// Task-set files (problems/task_set.hpp) and the random feasible tasks (problems/random_tasks.hpp):
// a written set reads back bit for bit, comments, blank lines, CRLF, a byte-order mark and any
// column order are accepted, every malformed or infeasible input is rejected with one line naming
// the file, the line and the column, and the generator's tasks are feasible and reproducible.
#include <gtest/gtest.h>

#include <stdlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/random_tasks.hpp"
#include "doggy/problems/task_set.hpp"
#include "doggy/robot/kinematics.hpp"
#include "doggy/robot/parameters.hpp"

namespace {

namespace fs = std::filesystem;
using doggy::problems::InitialState;
using doggy::problems::RandomTaskGenerator;
using doggy::problems::TaskSet;
using doggy::problems::TaskSetEntry;
using doggy::problems::TaskSetError;

const char* const kHeader = "id,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps,v_d_z_mps";
const char* const kStateHeader =
    "q1_rad,q2_rad,q3_rad,dq1_rad_per_s,dq2_rad_per_s,dq3_rad_per_s,theta1_rad,theta2_rad,theta3_rad,"
    "dtheta1_rad_per_s,dtheta2_rad_per_s,dtheta3_rad_per_s";
// The thesis' Table 5.1 task: on the head sphere, v_d tangent, t_d inside the 1 s horizon.
const char* const kGoodRow = "a,0.6,0,0,2.0233,1.7629,1.7629,0";

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

class TaskSetTest : public testing::Test {
 protected:
  TaskSetTest()
      : parameters_(doggy::robot::loadParameters(doggy::robot::defaultParameterFile())),
        config_(doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile())) {}

  TaskSet parse(const std::string& text) const {
    return doggy::problems::parseTaskSet(text, "tasks.csv", parameters_, config_);
  }

  /// parseTaskSet rejects `text` with exactly one line "tasks.csv:<line>: …" containing `fragment`.
  void expectRejected(const std::string& text, int line, const std::string& fragment) const {
    try {
      parse(text);
      ADD_FAILURE() << "accepted:\n" << text;
    } catch (const TaskSetError& error) {
      const std::string message = error.what();
      EXPECT_EQ(message.rfind("tasks.csv:" + std::to_string(line) + ": ", 0), 0u) << message;
      EXPECT_NE(message.find(fragment), std::string::npos) << "expected '" << fragment << "' in " << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    }
  }

  /// `count` generated tasks, every third with a random initial state inside the joint limits
  /// (full-precision doubles, a negative zero and a subnormal among them).
  TaskSet mixedSet(int count) const {
    TaskSet tasks = doggy::problems::randomTaskSet(parameters_, count, 5);
    std::mt19937_64 random(11);
    for (std::size_t i = 0; i < tasks.size(); i += 3) {
      InitialState x;
      for (Eigen::Index j = 0; j < 3; ++j) {
        x[j] = std::uniform_real_distribution<double>(parameters_.joints.lower_limit_rad[j],
                                                      parameters_.joints.upper_limit_rad[j])(random);
      }
      for (Eigen::Index j = 3; j < 12; ++j) x[j] = std::uniform_real_distribution<double>(-3.0, 3.0)(random);
      x[4] = -0.0;
      x[5] = 4.9e-324;
      tasks[i].initial_state = x;
    }
    return tasks;
  }

  doggy::robot::RobotParameters parameters_;
  doggy::problems::BattingConfig config_;
};

// --- round trip -------------------------------------------------------------------------------

TEST_F(TaskSetTest, AWrittenSetReadsBackBitForBit) {
  const TaskSet tasks = mixedSet(40);
  const std::string text = doggy::problems::formatTaskSet(tasks, "a comment\nover two lines");
  EXPECT_EQ(text.rfind("# a comment\n# over two lines\n", 0), 0u) << text;
  const TaskSet read = parse(text);
  ASSERT_EQ(read.size(), tasks.size());
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    SCOPED_TRACE(tasks[i].id);
    EXPECT_EQ(read[i].id, tasks[i].id);
    EXPECT_TRUE(sameBits(read[i].task.hit_time_s, tasks[i].task.hit_time_s));
    for (Eigen::Index j = 0; j < 3; ++j) {
      EXPECT_TRUE(sameBits(read[i].task.position_m[j], tasks[i].task.position_m[j]));
      EXPECT_TRUE(sameBits(read[i].task.velocity_mps[j], tasks[i].task.velocity_mps[j]));
    }
    ASSERT_EQ(read[i].initial_state.has_value(), tasks[i].initial_state.has_value());
    if (tasks[i].initial_state) {
      for (Eigen::Index j = 0; j < 12; ++j) {
        EXPECT_TRUE(sameBits((*read[i].initial_state)[j], (*tasks[i].initial_state)[j])) << "state entry " << j;
      }
    }
  }
  EXPECT_TRUE(std::signbit((*read[0].initial_state)[4]));  // −0 stays −0
  // Writing what was read gives the same text (the comment aside).
  EXPECT_EQ(doggy::problems::formatTaskSet(read, "a comment\nover two lines"), text);
}

TEST_F(TaskSetTest, WithoutInitialStatesTheStateColumnsAreLeftOut) {
  const TaskSet tasks = doggy::problems::randomTaskSet(parameters_, 3, 2);
  const std::string text = doggy::problems::formatTaskSet(tasks);
  EXPECT_EQ(text.substr(0, text.find('\n')), kHeader);
  for (const TaskSetEntry& entry : parse(text)) EXPECT_FALSE(entry.initial_state.has_value());
}

TEST_F(TaskSetTest, AcceptsCommentsBlankLinesCrlfByteOrderMarkSpacesAndAnyColumnOrder) {
  const std::string rows = std::string("\xEF\xBB\xBF") +
                           "# a task set\r\n"
                           "\r\n"
                           "  v_d_z_mps , id,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps\r\n"
                           "   # indented comment\r\n"
                           " 0 , first , 0.6, 0, 0, 2.0233, 1.7629, +1.7629\r\n"
                           "\n"
                           "0,second,5e-1,0,0,2.0233,1.7629,0\n"
                           "\n";
  const TaskSet tasks = parse(rows);
  ASSERT_EQ(tasks.size(), 2u);
  EXPECT_EQ(tasks[0].id, "first");
  EXPECT_EQ(tasks[0].task.hit_time_s, 0.6);
  EXPECT_EQ(tasks[0].task.position_m, Eigen::Vector3d(0, 0, 2.0233));
  EXPECT_EQ(tasks[0].task.velocity_mps, Eigen::Vector3d(1.7629, 1.7629, 0));
  EXPECT_EQ(tasks[1].id, "second");
  EXPECT_EQ(tasks[1].task.hit_time_s, 0.5);
  EXPECT_EQ(tasks[1].task.velocity_mps, Eigen::Vector3d(1.7629, 0, 0));
}

TEST_F(TaskSetTest, AnInitialStateIsReadAndARowMayLeaveItEmpty) {
  const std::string text = std::string(kHeader) + "," + kStateHeader + "\n" +
                           "a,0.6,0,0,2.0233,1.7629,1.7629,0,0.1,-0.2,0.3,1,2,3,0.11,-0.21,0.31,4,5,6\n" +
                           "b,0.6,0,0,2.0233,1.7629,1.7629,0,,,,,,,,,,,,\n";
  const TaskSet tasks = parse(text);
  ASSERT_EQ(tasks.size(), 2u);
  ASSERT_TRUE(tasks[0].initial_state.has_value());
  InitialState expected;
  expected << 0.1, -0.2, 0.3, 1, 2, 3, 0.11, -0.21, 0.31, 4, 5, 6;
  EXPECT_EQ(*tasks[0].initial_state, expected);
  EXPECT_FALSE(tasks[1].initial_state.has_value());
}

// --- rejections -------------------------------------------------------------------------------

TEST_F(TaskSetTest, SkippingKeepsTheGoodRowsAndEveryBadRowsMessage) {
  const std::string text =
      "id,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps,v_d_z_mps\n"
      "a,0.6,0,0,2.0233,1.7629,1.7629,0\n"
      "a,0.6,0,0,2.0233,1.7629,1.7629,0\n"   // duplicate id
      "b,0.6,0,0,2.5,0,0,0\n"                // off the head sphere
      "c,0.5,0,0,2.0233,1.7629,1.7629,0\n";
  std::vector<std::string> skipped;
  const TaskSet tasks = doggy::problems::parseTaskSet(text, "tasks.csv", parameters_, config_, &skipped);
  ASSERT_EQ(tasks.size(), 2u);
  EXPECT_EQ(tasks[0].id, "a");
  EXPECT_EQ(tasks[1].id, "c");
  ASSERT_EQ(skipped.size(), 2u);
  EXPECT_EQ(skipped[0].rfind("tasks.csv:3: id (column 1): duplicate id 'a' (also on line 2)", 0), 0u) << skipped[0];
  EXPECT_EQ(skipped[1].rfind("tasks.csv:4: task 'b'", 0), 0u) << skipped[1];
  // Without the list the first bad row ends the parse; a bad header always does.
  EXPECT_THROW(parse(text), TaskSetError);
  EXPECT_THROW(doggy::problems::parseTaskSet("id,t_d_s\na,0.6\n", "tasks.csv", parameters_, config_, &skipped),
               TaskSetError);
}

TEST_F(TaskSetTest, RejectsEmptyFilesAndFilesWithoutTasks) {
  expectRejected("", 1, "empty file: expected a header line starting id,t_d_s");
  expectRejected("# only a comment\n\n", 2, "only comments or blank lines");
  expectRejected("# comment\n" + std::string(kHeader) + "\n\n", 2, "no tasks after the header");
}

TEST_F(TaskSetTest, RejectsMissingUnknownAndDuplicateColumns) {
  expectRejected("id,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps\n", 1, "missing column v_d_z_mps");
  expectRejected("id,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps\n", 1, "missing columns t_d_s,v_d_z_mps");
  expectRejected(std::string(kHeader) + ",speed_mps\n", 1, "unknown column 'speed_mps' (column 9)");
  expectRejected(std::string(kHeader) + ",t_d_s\n", 1, "duplicate column 't_d_s' (columns 2 and 9)");
  expectRejected(std::string(kHeader) + ",\n", 1, "column 9 has no name");
  expectRejected(std::string(kHeader) + ",q1_rad,q2_rad\n", 1,
                 "the initial state needs all twelve columns or none; missing q3_rad,dq1_rad_per_s");
}

TEST_F(TaskSetTest, RejectsBadAndDuplicateIds) {
  const std::string header = std::string(kHeader) + "\n";
  expectRejected(header + kGoodRow + "\n" + kGoodRow + "\n", 3, "id (column 1): duplicate id 'a' (also on line 2)");
  expectRejected(header + "a b,0.6,0,0,2.0233,1.7629,1.7629,0\n", 2, "id (column 1): 'a b' is not a task id");
  expectRejected(header + ",0.6,0,0,2.0233,1.7629,1.7629,0\n", 2, "'' is not a task id");
  expectRejected(header + std::string(65, 'x') + ",0.6,0,0,2.0233,1.7629,1.7629,0\n", 2, "is not a task id");
}

TEST_F(TaskSetTest, RejectsUnparsableNonFiniteAndMissingNumbers) {
  const std::string header = std::string(kHeader) + "\n";
  expectRejected(header + "a,0.6,0.1.2,0,2.0233,1.7629,1.7629,0\n", 2, "p_d_x_m (column 3): not a number: '0.1.2'");
  expectRejected(header + "a,0.6,0,0,2.0233,1.7629,1.7629,0x1\n", 2, "v_d_z_mps (column 8): not a number: '0x1'");
  expectRejected(header + "a,nan,0,0,2.0233,1.7629,1.7629,0\n", 2, "t_d_s (column 2): must be finite, got 'nan'");
  expectRejected(header + "a,0.6,0,0,inf,1.7629,1.7629,0\n", 2, "p_d_z_m (column 5): must be finite, got 'inf'");
  expectRejected(header + "a,0.6,0,0,2.0233,1e999,1.7629,0\n", 2, "v_d_x_mps (column 6): number out of range");
  expectRejected(header + "a,,0,0,2.0233,1.7629,1.7629,0\n", 2, "t_d_s (column 2): missing value");
  expectRejected(header + "a,0.6,0,0,2.0233,1.7629,1.7629\n", 2, "expected 8 values (one per header column), got 7");
  expectRejected(header + kGoodRow + ",1\n", 2, "expected 8 values (one per header column), got 9");
}

TEST_F(TaskSetTest, RejectsInfeasibleTasksWithTheTaskCheckMessage) {
  const std::string header = std::string(kHeader) + "\n";
  expectRejected(header + "a,0.6,0,0,2.1,1.7629,1.7629,0\n", 2, "task 'a': task: p_d = (0, 0, 2.1) m is");
  expectRejected(header + "a,0.6,0,0,2.0233,1.7629,1.7629,0.5\n", 2, "task 'a': task: v_d has a radial component");
  expectRejected(header + "a,1.5,0,0,2.0233,1.7629,1.7629,0\n", 2, "task 'a': task: t_d = 1.5 s is outside the horizon");
}

TEST_F(TaskSetTest, RejectsInitialStatesOutsideTheJointRangeOrHalfGiven) {
  const std::string header = std::string(kHeader) + "," + kStateHeader + "\n";
  const std::string task = "a,0.6,0,0,2.0233,1.7629,1.7629,0,";
  expectRejected(header + task + "0,5,0,0,0,0,0,0,0,0,0,0\n", 2, "q2_rad (column 10): 5 rad is outside the joint range");
  expectRejected(header + task + "0,0,0,0,0,0,,0,0,0,0,0\n", 2, "theta1_rad (column 15): missing value");
}

TEST_F(TaskSetTest, LoadNamesAMissingFileOrAFolder) {
  const fs::path missing = fs::temp_directory_path() / "doggy-no-such-task-set.csv";
  try {
    doggy::problems::loadTaskSet(missing, parameters_, config_);
    ADD_FAILURE() << "no error";
  } catch (const TaskSetError& error) {
    EXPECT_EQ(std::string(error.what()), missing.string() + ": cannot open task-set file");
  }
  try {
    doggy::problems::loadTaskSet(fs::temp_directory_path(), parameters_, config_);
    ADD_FAILURE() << "no error";
  } catch (const TaskSetError& error) {
    EXPECT_NE(std::string(error.what()).find("is a folder, not a task-set file"), std::string::npos) << error.what();
  }
}

TEST_F(TaskSetTest, WritingRejectsWhatCouldNotBeReadBack) {
  EXPECT_THROW(doggy::problems::formatTaskSet({}), TaskSetError);
  TaskSet tasks = doggy::problems::randomTaskSet(parameters_, 2, 1);
  tasks[1].id = tasks[0].id;
  EXPECT_THROW(doggy::problems::formatTaskSet(tasks), TaskSetError);
  tasks[1].id = "has,comma";
  EXPECT_THROW(doggy::problems::formatTaskSet(tasks), TaskSetError);
  tasks[1].id = "ok";
  tasks[1].task.velocity_mps.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(doggy::problems::formatTaskSet(tasks), TaskSetError);
}

// --- the random tasks -------------------------------------------------------------------------

TEST_F(TaskSetTest, GeneratedTasksAreFeasible) {
  const doggy::problems::RandomTaskRanges ranges;
  RandomTaskGenerator generator(parameters_, 3, ranges);
  const doggy::robot::RigidChain chain = doggy::robot::makeRigidChain(parameters_);
  const Eigen::Vector3d pivot_m = doggy::robot::pitchRollPivot(parameters_.geometry);
  for (int i = 0; i < 500; ++i) {
    SCOPED_TRACE(i);
    Eigen::Vector3d q;
    const doggy::problems::HitTask task = generator.next(&q);
    EXPECT_NO_THROW(doggy::problems::validateTask(task, parameters_.geometry, config_.horizon_s,
                                                  parameters_.sample_time_s, config_.task_tolerances));
    for (Eigen::Index j = 0; j < 3; ++j) {
      EXPECT_GE(q[j], ranges.joint_range_fraction * parameters_.joints.lower_limit_rad[j]);
      EXPECT_LE(q[j], ranges.joint_range_fraction * parameters_.joints.upper_limit_rad[j]);
    }
    EXPECT_LT((chain.headPosition(q) - task.position_m).norm(), 1e-12);
    const Eigen::Vector3d offset_m = task.position_m - pivot_m;
    EXPECT_NEAR(offset_m.norm(), parameters_.geometry.roll_to_head_m, 1e-12);
    EXPECT_LT(std::abs(task.velocity_mps.dot(offset_m.normalized())), 1e-12);
    EXPECT_GE(task.velocity_mps.norm(), ranges.min_speed_mps - 1e-12);
    EXPECT_LE(task.velocity_mps.norm(), ranges.max_speed_mps + 1e-12);
    EXPECT_GE(task.hit_time_s, ranges.min_hit_time_s);
    EXPECT_LE(task.hit_time_s, ranges.max_hit_time_s);
  }
}

TEST_F(TaskSetTest, TheSameSeedGivesTheSameTasks) {
  RandomTaskGenerator a(parameters_, 42);
  RandomTaskGenerator b(parameters_, 42);
  RandomTaskGenerator c(parameters_, 43);
  bool differs = false;
  for (int i = 0; i < 20; ++i) {
    const doggy::problems::HitTask ta = a.next();
    const doggy::problems::HitTask tb = b.next();
    const doggy::problems::HitTask tc = c.next();
    EXPECT_TRUE(sameBits(ta.hit_time_s, tb.hit_time_s));
    for (Eigen::Index j = 0; j < 3; ++j) {
      EXPECT_TRUE(sameBits(ta.position_m[j], tb.position_m[j]));
      EXPECT_TRUE(sameBits(ta.velocity_mps[j], tb.velocity_mps[j]));
    }
    differs = differs || ta.hit_time_s != tc.hit_time_s || ta.position_m != tc.position_m;
  }
  EXPECT_TRUE(differs) << "seeds 42 and 43 gave the same tasks";
}

TEST_F(TaskSetTest, GeneratedSetsAreNumberedFromTaskOne) {
  const TaskSet tasks = doggy::problems::randomTaskSet(parameters_, 12, 1);
  ASSERT_EQ(tasks.size(), 12u);
  EXPECT_EQ(tasks.front().id, "task-001");
  EXPECT_EQ(tasks.back().id, "task-012");
  EXPECT_EQ(doggy::problems::generatedTaskId(0, 1000), "task-0001");
  EXPECT_EQ(doggy::problems::generatedTaskId(999, 1000), "task-1000");
  // The set is the generator's sequence.
  RandomTaskGenerator generator(parameters_, 1);
  for (const TaskSetEntry& entry : tasks) {
    const doggy::problems::HitTask task = generator.next();
    EXPECT_TRUE(sameBits(entry.task.hit_time_s, task.hit_time_s)) << entry.id;
    EXPECT_FALSE(entry.initial_state.has_value());
  }
  EXPECT_THROW(doggy::problems::randomTaskSet(parameters_, 0, 1), std::invalid_argument);
}

TEST_F(TaskSetTest, BadRangesAreRejected) {
  doggy::problems::RandomTaskRanges ranges;
  ranges.joint_range_fraction = 1.5;
  EXPECT_THROW(RandomTaskGenerator(parameters_, 1, ranges), std::invalid_argument);
  ranges = {};
  ranges.min_speed_mps = 3.0;
  EXPECT_THROW(RandomTaskGenerator(parameters_, 1, ranges), std::invalid_argument);
  ranges = {};
  ranges.max_hit_time_s = std::numeric_limits<double>::infinity();
  EXPECT_THROW(RandomTaskGenerator(parameters_, 1, ranges), std::invalid_argument);
}

// The built-in task set of `doggy bench` is what `doggy tasks generate --n 10 --seed 1` gives.
TEST_F(TaskSetTest, TheShippedDefaultSetIsTheSeedOneSet) {
  const TaskSet shipped =
      doggy::problems::loadTaskSet(fs::path(DOGGY_SOURCE_DIR) / "experiments/tasks/default.csv", parameters_, config_);
  const TaskSet generated = doggy::problems::randomTaskSet(parameters_, 10, 1);
  ASSERT_EQ(shipped.size(), generated.size());
  for (std::size_t i = 0; i < shipped.size(); ++i) {
    SCOPED_TRACE(generated[i].id);
    EXPECT_EQ(shipped[i].id, generated[i].id);
    EXPECT_TRUE(sameBits(shipped[i].task.hit_time_s, generated[i].task.hit_time_s));
    for (Eigen::Index j = 0; j < 3; ++j) {
      EXPECT_TRUE(sameBits(shipped[i].task.position_m[j], generated[i].task.position_m[j]));
      EXPECT_TRUE(sameBits(shipped[i].task.velocity_mps[j], generated[i].task.velocity_mps[j]));
    }
    EXPECT_FALSE(shipped[i].initial_state.has_value());
  }
}

}  // namespace
