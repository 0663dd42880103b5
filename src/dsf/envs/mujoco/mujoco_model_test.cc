#include "dsf/envs/mujoco/mujoco_model.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

namespace dsf {
namespace {

// A pendulum: one hinge, one motor.
constexpr const char* kPendulum = R"(
<mujoco model="pendulum">
  <option timestep="0.01"/>
  <worldbody>
    <body name="pole">
      <joint name="hinge" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.02" mass="1"/>
    </body>
  </worldbody>
  <actuator><motor joint="hinge" gear="1"/></actuator>
</mujoco>)";

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// A directory holding one copy of the pendulum as pendulum.xml.
class ModelFile : public testing::Test {
 protected:
  void SetUp() override {
    if (const char* dir = std::getenv("DSF_MODELS_DIR")) saved_dir_ = dir;
    dir_ = std::filesystem::temp_directory_path() /
           ("dsf_mujoco_model_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    std::ofstream(dir_ / "pendulum.xml") << kPendulum;
  }
  void TearDown() override {
    if (saved_dir_.empty()) {
      unsetenv("DSF_MODELS_DIR");
    } else {
      setenv("DSF_MODELS_DIR", saved_dir_.c_str(), 1);
    }
    std::filesystem::remove_all(dir_);
  }
  std::string Path() const { return (dir_ / "pendulum.xml").string(); }
  std::filesystem::path dir_;
  std::string saved_dir_;  // DSF_MODELS_DIR before the test, "" if unset
};

TEST(LoadModelFromXml, CompilesATinyInlineModel) {
  const auto model = LoadModelFromXml(kPendulum);
  ASSERT_TRUE(model.ok()) << model.status().message();
  EXPECT_EQ((*model)->nq, 1);
  EXPECT_EQ((*model)->nu, 1);
  EXPECT_DOUBLE_EQ((*model)->opt.timestep, 0.01);

  // its data starts at qpos0 and steps
  MjDataPtr d = MakeData(**model);
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->qpos[0], 0.0);
  d->qvel[0] = 1.0;
  mj_step(model->get(), d.get());
  EXPECT_NEAR(d->qpos[0], 0.01, 1e-3);
  EXPECT_TRUE(TakeWarnings(d.get()).ok());
}

TEST(LoadModelFromXml, BadXmlCarriesMujocosMessage) {
  const auto model =
      LoadModelFromXml("<mujoco><worldbody><bogus/></worldbody></mujoco>");
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.status().code(), StatusCode::kInvalidArgument);
  // MuJoCo's schema error names the element
  EXPECT_TRUE(Contains(model.status().message(), "unrecognized element"))
      << model.status().message();
  EXPECT_TRUE(Contains(model.status().message(), "bogus"))
      << model.status().message();

  const auto not_xml = LoadModelFromXml("this is not XML");
  ASSERT_FALSE(not_xml.ok());
  EXPECT_TRUE(Contains(not_xml.status().message(), "MuJoCo could not load"))
      << not_xml.status().message();
}

TEST(LoadModelFromXml, AModelWithACompilerErrorFails) {
  // a hinge on a body without mass: MuJoCo's compiler rejects it
  const auto model = LoadModelFromXml(R"(
<mujoco><worldbody><body><joint type="hinge"/></body></worldbody></mujoco>)");
  ASSERT_FALSE(model.ok());
  EXPECT_TRUE(Contains(model.status().message(), "mass"))
      << model.status().message();
}

TEST_F(ModelFile, TwoLoadsOfOneFileShareOneModel) {
  const auto a = LoadModel(Path());
  const auto b = LoadModel(Path());
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_TRUE(b.ok()) << b.status().message();
  EXPECT_EQ(a->get(), b->get());
  EXPECT_EQ((*a)->nq, 1);

  // the same file named relative to the models directory
  setenv("DSF_MODELS_DIR", dir_.c_str(), 1);
  EXPECT_EQ(ModelsDir(), dir_.string());
  const auto c = LoadModel("pendulum.xml");
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->get(), a->get());
}

TEST_F(ModelFile, AModelIsFreedWithItsLastHolderAndLoadedAgain) {
  std::weak_ptr<const mjModel> weak;
  {
    const auto a = LoadModel(Path());
    ASSERT_TRUE(a.ok());
    weak = *a;
  }
  EXPECT_TRUE(weak.expired());
  const auto b = LoadModel(Path());
  ASSERT_TRUE(b.ok());
  EXPECT_EQ((*b)->nq, 1);
}

TEST_F(ModelFile, AMissingFileIsNotFound) {
  const auto model = LoadModel((dir_ / "nothing.xml").string());
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.status().code(), StatusCode::kNotFound);
  EXPECT_TRUE(Contains(model.status().message(), "nothing.xml"));
  EXPECT_TRUE(Contains(model.status().message(), "DSF_MODELS_DIR"));
}

TEST(ModelsDir, DefaultsToTheSourceTreesModels) {
  // without the override, whatever the caller's environment holds
  const char* set = std::getenv("DSF_MODELS_DIR");
  const std::string saved = set != nullptr ? set : "";
  ::unsetenv("DSF_MODELS_DIR");
  const std::filesystem::path dir = ModelsDir();
  if (set != nullptr) ::setenv("DSF_MODELS_DIR", saved.c_str(), 1);
  EXPECT_EQ(dir.filename(), "models");
  EXPECT_TRUE(std::filesystem::is_regular_file(dir / "reacher.xml"));
}

TEST(TakeWarnings, ReportsABadQposByNameAndClearsIt) {
  const auto model = LoadModelFromXml(kPendulum);
  ASSERT_TRUE(model.ok());
  MjDataPtr d = MakeData(**model);
  d->qpos[0] = std::nan("");
  mj_step(model->get(), d.get());

  const Status first = TakeWarnings(d.get());
  ASSERT_FALSE(first.ok());
  EXPECT_TRUE(Contains(first.message(), "bad qpos")) << first.message();
  // MuJoCo's own text comes along
  EXPECT_TRUE(Contains(first.message(), "QPOS")) << first.message();
  for (int i = 0; i < mjNWARNING; ++i) EXPECT_EQ(d->warning[i].number, 0);
  EXPECT_TRUE(TakeWarnings(d.get()).ok());
}

TEST(MujocoErrors, ThrowInsteadOfExiting) {
  const auto model = LoadModelFromXml(kPendulum);
  ASSERT_TRUE(model.ok());
  MjDataPtr d = MakeData(**model);
  // more than the whole mjData stack: MuJoCo calls mju_error
  try {
    mj_stackAlloc(d.get(), d->nstack + 1);
    ADD_FAILURE() << "mj_stackAlloc did not raise a MuJoCo error";
  } catch (const std::exception& e) {
    EXPECT_TRUE(Contains(e.what(), "MuJoCo error: Stack overflow")) << e.what();
  }
  // the data is still usable after a reset
  mj_resetData(model->get(), d.get());
  mj_step(model->get(), d.get());
  EXPECT_TRUE(TakeWarnings(d.get()).ok());
}

TEST(MujocoErrors, AnEngineErrorWhileCompilingIsAStatus) {
  // a stack too small for the compiler's own forward pass
  const auto model = LoadModelFromXml(R"(
<mujoco>
  <size nstack="10"/>
  <worldbody>
    <body><joint type="hinge"/><geom type="sphere" size="0.1"/></body>
  </worldbody>
</mujoco>)");
  ASSERT_FALSE(model.ok());
  EXPECT_TRUE(Contains(model.status().message(), "Stack overflow"))
      << model.status().message();
}

}  // namespace
}  // namespace dsf
