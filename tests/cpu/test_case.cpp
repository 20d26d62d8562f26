// Case files: TOML through toml++, key validation, overrides and particle generation.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "case/case_loader.hpp"
#include "mps/case.hpp"
#include "support/case_errors.hpp"

namespace mps {
namespace {

std::string case_path(const std::string& name) {
  return std::string(MPS_SOURCE_DIR) + "/cases/" + name;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// A small valid case; the line numbers matter to the error tests below.
const std::string kMinimal = R"([case]
name = "mini"
dim = 3

[particles]
spacing = 0.01

[physics]
sound_speed = 10
gravity = [0, 0, -9.81]

[time]
end = 0.1

[tank]
interior = [0.05, 0.04, 0.06]

[fluid]
size = [0.02, 0.04, 0.03]
)";

// kMinimal with 1-based line `line` replaced by `replacement` (which may hold several
// lines, or be empty to blank it).
std::string replace_line(const std::string& text, int line, const std::string& replacement) {
  std::istringstream in(text);
  std::string out, current;
  for (int n = 1; std::getline(in, current); ++n) out += (n == line ? replacement : current) + "\n";
  return out;
}

// Expects parse_case of text as mini.toml to throw a CaseError holding every fragment.
void expect_case_error(const std::string& text, const std::vector<std::string>& fragments,
                       const std::vector<std::string>& overrides = {}) {
  testing::expect_case_error(text, "mini.toml", fragments, overrides);
}

// Lattice steps a solid particle lies outside the interior (the generator's layer).
long layer_of(const Vec3& r, double l0, const long interior[3], int dim) {
  const double x[3] = {r.x, r.y, r.z};
  long layer = 0;
  for (int k = 0; k < dim; ++k) {
    const long i = std::lround(x[k] / l0);
    if (i < 0) layer = std::max(layer, -i);
    if (i >= interior[k]) layer = std::max(layer, i - interior[k] + 1);
  }
  return layer;
}

TEST(CaseFiles, TextbookDamBreakHasTheTextbookCounts) {
  const Case c = load_case(case_path("textbook_dambreak.toml"));
  EXPECT_EQ(c.name, "textbook_dambreak");
  EXPECT_EQ(c.physics.scheme, Scheme::kTextbook);
  EXPECT_EQ(c.particles.count(kFluid), 3380u);
  EXPECT_EQ(c.particles.count(kWall), 15756u);
  EXPECT_EQ(c.particles.count(kDummy), 0u);
  EXPECT_EQ(c.particles.size(), 19136u);
  EXPECT_DOUBLE_EQ(c.physics.dt_fixed, 5e-4);
  EXPECT_DOUBLE_EQ(c.physics.sound_speed, 22.0);
  EXPECT_DOUBLE_EQ(c.physics.gravity[2], -9.8);
  EXPECT_DOUBLE_EQ(c.physics.domain_max[2], 1.2);
  EXPECT_NEAR(c.column_width, 0.26, 1e-12);   // 13 points
  EXPECT_NEAR(c.column_height, 0.52, 1e-12);  // 26 points
}

TEST(CaseFiles, PaperDamBreakHas225472Particles) {
  const Case c = load_case(case_path("dambreak.toml"));
  EXPECT_EQ(c.particles.count(kFluid), 110032u);
  EXPECT_EQ(c.particles.count(kWall), 37008u);  // (152 x 28 x 93) - (150 x 26 x 92)
  EXPECT_EQ(c.particles.count(kDummy), 78432u);
  EXPECT_EQ(c.particles.size(), 225472u);
  EXPECT_EQ(c.physics.scheme, Scheme::kPFlow);
  EXPECT_DOUBLE_EQ(c.physics.dt_fixed, 0.0);
  // The paper's bucket grid, z vertical: 70 x 14 x 70.
  const double re_max =
      std::max({c.physics.re_density, c.physics.re_gradient, c.physics.re_laplacian});
  const double bucket = re_max * c.physics.l0 * (1 + c.physics.bucket_skin);
  const int expected[3] = {70, 14, 70};
  for (int k = 0; k < 3; ++k) {
    const double extent = c.physics.domain_max[k] - c.physics.domain_min[k];
    EXPECT_EQ(static_cast<int>(std::ceil(extent / bucket)), expected[k]) << "axis " << k;
  }
}

TEST(CaseFiles, SmallCasesHaveTheirCounts) {
  const Case small = load_case(case_path("dambreak_small.toml"));
  EXPECT_EQ(small.particles.count(kFluid), 2000u);
  EXPECT_EQ(small.particles.size(), 14588u);
  EXPECT_NEAR(small.column_width, 0.1, 1e-12);
  EXPECT_NEAR(small.column_height, 0.2, 1e-12);
  EXPECT_DOUBLE_EQ(small.wall_face_x, -0.005);
  EXPECT_DOUBLE_EQ(small.floor_z, -0.005);

  const Case still = load_case(case_path("hydrostatic.toml"));
  EXPECT_EQ(still.particles.count(kFluid), 2000u);
  EXPECT_EQ(still.particles.size(), 7448u);
  EXPECT_DOUBLE_EQ(still.run.output_interval, 0.05);
}

TEST(CaseFiles, SolidLayersAreTypedByDistanceFromTheInterior) {
  const Case c = load_case(case_path("dambreak_small.toml"));
  const long interior[3] = {50, 10, 25};
  const ParticleSet& p = c.particles;
  std::size_t fluid_seen = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const long layer = layer_of(p.position[i], c.physics.l0, interior, 3);
    if (p.type[i] == kFluid) {
      EXPECT_EQ(layer, 0);
      EXPECT_EQ(fluid_seen++, i) << "fluid particles come first";
    } else if (p.type[i] == kWall) {
      EXPECT_EQ(layer, 1) << "a wall particle touches the interior";
    } else {
      ASSERT_EQ(p.type[i], kDummy);
      EXPECT_TRUE(layer == 2 || layer == 3) << "layer " << layer;
    }
    EXPECT_GE(p.position[i].z, -0.0305f);
    EXPECT_LE(p.position[i].z, 0.2405f) << "no solid above the open top";
  }
  EXPECT_EQ(fluid_seen, 2000u);
}

TEST(CaseFiles, IdsAreZeroToNMinusOneAndUnique) {
  const Case c = load_case(case_path("textbook_dambreak.toml"));
  std::set<std::int64_t> ids;
  for (std::size_t i = 0; i < c.particles.size(); ++i) {
    EXPECT_EQ(c.particles.id[i], static_cast<std::int64_t>(i));
    ids.insert(c.particles.id[i]);
  }
  EXPECT_EQ(ids.size(), c.particles.size());
}

TEST(CaseFiles, TwoDimensionalCaseLiesInTheXYPlane) {
  const Case c = load_case(case_path("dambreak_2d.toml"));
  EXPECT_EQ(c.physics.dim, 2);
  EXPECT_EQ(c.particles.count(kFluid), 800u);
  EXPECT_EQ(c.particles.size(), 1538u);
  for (const Vec3& r : c.particles.position) EXPECT_EQ(r.z, 0.0f);
  EXPECT_DOUBLE_EQ(c.physics.gravity[1], -9.81);
  EXPECT_DOUBLE_EQ(c.physics.gravity[2], 0.0);
  EXPECT_DOUBLE_EQ(c.physics.domain_min[2], 0.0);
  EXPECT_DOUBLE_EQ(c.physics.domain_max[2], 0.0);
  EXPECT_NEAR(c.column_height, 0.2, 1e-12);
}

TEST(CaseFiles, DefaultsApplyWhenKeysAreAbsent) {
  const Case c = parse_case(kMinimal, "mini.toml");
  EXPECT_EQ(c.source_path, "mini.toml");
  EXPECT_EQ(c.physics.scheme, Scheme::kPFlow);
  EXPECT_DOUBLE_EQ(c.physics.rho, 1000.0);
  EXPECT_DOUBLE_EQ(c.physics.nu, 1e-6);
  EXPECT_DOUBLE_EQ(c.physics.re_density, 2.1);
  EXPECT_DOUBLE_EQ(c.physics.re_gradient, 2.1);
  EXPECT_DOUBLE_EQ(c.physics.re_laplacian, 2.1);
  EXPECT_TRUE(c.physics.clip_negative_pressure);
  EXPECT_DOUBLE_EQ(c.physics.restitution, 0.2);
  EXPECT_DOUBLE_EQ(c.physics.collision_distance, 0.9);
  EXPECT_DOUBLE_EQ(c.physics.dt_fixed, 0.0);
  EXPECT_DOUBLE_EQ(c.physics.cfl, 0.1);
  EXPECT_DOUBLE_EQ(c.physics.acoustic, 0.2);
  EXPECT_DOUBLE_EQ(c.physics.dt_max, 1e-3);
  EXPECT_DOUBLE_EQ(c.physics.bucket_skin, 0.1);
  EXPECT_DOUBLE_EQ(c.run.output_interval, 0.02);
  // Interior 5 x 4 x 6 points, 1 wall + 2 dummy layers (L = 3).
  EXPECT_DOUBLE_EQ(c.physics.domain_min[0], -0.035);
  EXPECT_DOUBLE_EQ(c.physics.domain_max[0], 0.075);
  EXPECT_DOUBLE_EQ(c.physics.domain_max[1], 0.065);
  EXPECT_DOUBLE_EQ(c.physics.domain_max[2], 0.15);
  EXPECT_EQ(c.particles.count(kFluid), 3u * 4u * 4u);
  EXPECT_EQ(c.particles.size(), 48u + (11u * 10u * 9u - 5u * 4u * 6u));
}

TEST(CaseFiles, OverridesReplaceKeysAndAreRecordedInTheText) {
  const Case c =
      parse_case(kMinimal, "mini.toml",
                 {"physics.sound_speed=15", "fluid.size = [0.05, 0.04, 0.06]", "time.dt=1e-4"});
  EXPECT_DOUBLE_EQ(c.physics.sound_speed, 15.0);
  EXPECT_DOUBLE_EQ(c.physics.dt_fixed, 1e-4);
  EXPECT_EQ(c.particles.count(kFluid), 5u * 4u * 6u);
  EXPECT_EQ(c.text.rfind(kMinimal, 0), 0u) << "the text starts with the file";
  EXPECT_NE(c.text.find("# --set physics.sound_speed=15\n"), std::string::npos);
  EXPECT_NE(c.text.find("# --set time.dt=1e-4\n"), std::string::npos);
}

TEST(CaseFiles, ParallelDecompositionDefaultsToBisection) {
  const Case plain = parse_case(kMinimal, "mini.toml");
  EXPECT_EQ(plain.run.decomposition, DecompositionKind::kBisection);
  EXPECT_FALSE(plain.run.decomposition_given);
  const Case slabs = parse_case(kMinimal + "[parallel]\ndecomposition = \"slabs\"\n", "mini.toml");
  EXPECT_EQ(slabs.run.decomposition, DecompositionKind::kSlabs);
  EXPECT_TRUE(slabs.run.decomposition_given);
  const Case set = parse_case(kMinimal, "mini.toml", {"parallel.decomposition=\"bisection\""});
  EXPECT_EQ(set.run.decomposition, DecompositionKind::kBisection);
  EXPECT_TRUE(set.run.decomposition_given);
  expect_case_error(kMinimal + "[parallel]\ndecomposition = \"cubes\"\n",
                    {"mini.toml:21:", "'parallel.decomposition'",
                     "must be \"bisection\" or \"slabs\" (got \"cubes\")"});
}

// output.parallel_hdf5 defaults to what the build can do and is never silently ignored:
// asking for it on a build with serial HDF5 names the line, the key and why.
TEST(CaseFiles, ParallelHdf5DefaultsToWhatTheBuildHas) {
  const Case plain = parse_case(kMinimal, "mini.toml");
  EXPECT_EQ(plain.run.parallel_hdf5, kHaveParallelHdf5);
  EXPECT_FALSE(plain.run.parallel_hdf5_given);
  const Case off = parse_case(kMinimal + "[output]\nparallel_hdf5 = false\n", "mini.toml");
  EXPECT_FALSE(off.run.parallel_hdf5);
  EXPECT_TRUE(off.run.parallel_hdf5_given);
  const std::string on = kMinimal + "[output]\nparallel_hdf5 = true\n";
  if (kHaveParallelHdf5) {
    EXPECT_TRUE(parse_case(on, "mini.toml").run.parallel_hdf5);
  } else {
    expect_case_error(on, {"mini.toml:21:", "'output.parallel_hdf5'", "HDF5 is serial"});
    expect_case_error(kMinimal, {"--set", "'output.parallel_hdf5'", "HDF5 is serial"},
                      {"output.parallel_hdf5=true"});
  }
  expect_case_error(kMinimal + "[output]\nparallel_hdf5 = 1\n",
                    {"mini.toml:21:", "'output.parallel_hdf5'"});
}

TEST(CaseErrors, UnknownKey) {
  expect_case_error(replace_line(kMinimal, 9, "sound_sped = 10"),
                    {"mini.toml:9:", "'physics.sound_sped'", "unknown key"});
}

TEST(CaseErrors, UnknownSection) {
  expect_case_error(kMinimal + "[fluids]\norigin = [0, 0, 0]\n",
                    {"mini.toml:20:", "unknown section [fluids]"});
}

TEST(CaseErrors, WrongType) {
  expect_case_error(replace_line(kMinimal, 6, "spacing = \"small\""),
                    {"mini.toml:6:", "'particles.spacing'", "must be a number"});
  expect_case_error(replace_line(kMinimal, 10, "gravity = [0, -9.81]"),
                    {"mini.toml:10:", "'physics.gravity'", "array of 3 numbers", "[0, -9.81]"});
  expect_case_error(replace_line(kMinimal, 16, "interior = [0.05, 0.04, 0.06]\nwall_layers = 1.5"),
                    {"mini.toml:17:", "'tank.wall_layers'", "must be an integer (got 1.5)"});
  expect_case_error(replace_line(kMinimal, 3, "dim = 4"),
                    {"mini.toml:3:", "'case.dim'", "must be 2 or 3"});
  expect_case_error(replace_line(kMinimal, 2, "name = \"mini\"\nscheme = \"sph\""),
                    {"mini.toml:3:", "'case.scheme'", "\"sph\""});
}

TEST(CaseErrors, NegativeSpacing) {
  expect_case_error(replace_line(kMinimal, 6, "spacing = -0.01"),
                    {"mini.toml:6:", "'particles.spacing'", "must be > 0 (got -0.01)"});
}

TEST(CaseErrors, RadiusSmallerThanSpacing) {
  expect_case_error(
      replace_line(kMinimal, 10, "gravity = [0, 0, -9.81]\nradius_laplacian = 0.5"),
      {"mini.toml:11:", "'physics.radius_laplacian'", "radius smaller than spacing", "0.5"});
}

TEST(CaseErrors, FluidOutsideTheTank) {
  expect_case_error(replace_line(kMinimal, 19, "size = [0.1, 0.04, 0.03]"),
                    {"mini.toml:19:", "'fluid.size'", "fluid block outside the tank interior"});
  expect_case_error(replace_line(kMinimal, 19, "size = [0.02, 0.04, 0.03]\norigin = [-0.01, 0, 0]"),
                    {"mini.toml:20:", "'fluid.origin'", "fluid block outside the tank interior"});
}

TEST(CaseErrors, MissingRequiredKey) {
  expect_case_error(replace_line(kMinimal, 13, ""),
                    {"mini.toml:12:", "'time.end'", "required key is missing"});
  // Without its section the error points at line 1.
  expect_case_error(replace_line(replace_line(kMinimal, 12, ""), 13, ""),
                    {"mini.toml:1:", "'time.end'", "required key is missing"});
}

TEST(CaseErrors, BadOverride) {
  expect_case_error(kMinimal, {"--set 'physics.sound_speed=abc'", "physics.sound_speed"},
                    {"physics.sound_speed=abc"});
  expect_case_error(kMinimal, {"--set 'physics.sound_speed=-1'", "must be > 0 (got -1)"},
                    {"physics.sound_speed=-1"});
  expect_case_error(kMinimal, {"--set 'physics.speed=1'", "'physics.speed'", "unknown key"},
                    {"physics.speed=1"});
  expect_case_error(kMinimal, {"--set 'sound_speed'", "expected section.key=value"},
                    {"sound_speed"});
}

TEST(CaseErrors, DuplicateKey) {
  expect_case_error(replace_line(kMinimal, 6, "spacing = 0.01\nspacing = 0.02"),
                    {"mini.toml:7:", "'particles.spacing'", "duplicate key (first at line 6)"});
}

TEST(CaseErrors, UnterminatedStringAndArray) {
  expect_case_error(replace_line(kMinimal, 2, "name = \"mini"),
                    {"mini.toml:2:", "'case.name'", "unterminated string"});
  expect_case_error(replace_line(kMinimal, 10, "gravity = [0, 0, -9.81"),
                    {"mini.toml:10:", "'physics.gravity'", "unterminated array"});
}

TEST(CaseErrors, BadNumberAndJunk) {
  expect_case_error(
      replace_line(kMinimal, 9, "sound_speed = 1.0.0"),
      {"mini.toml:9:", "'physics.sound_speed'", "Error while parsing floating-point"});
  expect_case_error(
      replace_line(kMinimal, 9, "sound_speed = 10 m/s"),
      {"mini.toml:9:", "'physics.sound_speed'", "expected a comment or whitespace, saw 'm'"});
  expect_case_error(replace_line(kMinimal, 4, "what is this"), {"mini.toml:4:", "'='"});
}

TEST(CaseErrors, DomainMustHoldEveryParticle) {
  expect_case_error(kMinimal + "[domain]\nmax = [0.2, 0.2, 0.04]\n",
                    {"mini.toml:21:", "'domain.max'", "z max 0.04"});
}

TEST(CaseErrors, TooManyParticles) {
  expect_case_error(replace_line(kMinimal, 6, "spacing = 1e-6"),
                    {"mini.toml:6:", "'particles.spacing'", "particles"});
  EXPECT_THROW(parse_case_limited(kMinimal, "mini.toml", {}, 10), CaseError);
}

TEST(CaseErrors, MissingFile) {
  EXPECT_THROW(load_case(case_path("no_such_case.toml")), CaseError);
}

// Applies one random edit: characters deleted, inserted or replaced, a line
// duplicated, or the text truncated.
void mutate(std::string& text, std::mt19937& rng) {
  static const std::string kAlphabet = "0123456789.-+eE[]\",=# \n\tabcxyz_";
  auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n)(rng); };
  const char c =
      pick(9) == 0 ? static_cast<char>(pick(255)) : kAlphabet[pick(kAlphabet.size() - 1)];
  const std::size_t at = pick(text.size());
  switch (pick(5)) {
    case 0:
      if (at < text.size()) text.erase(at, 1 + pick(3));
      break;
    case 1:
    case 2:
      text.insert(at, 1, c);
      break;
    case 3:
      if (at < text.size()) text[at] = c;
      break;
    case 4: {
      const std::size_t start = text.rfind('\n', at == 0 ? 0 : at - 1);
      const std::size_t from = start == std::string::npos ? 0 : start + 1;
      const std::size_t end = text.find('\n', from);
      text.insert(from,
                  text.substr(from, end == std::string::npos ? std::string::npos : end - from + 1));
      break;
    }
    default:
      text.resize(at);
  }
}

TEST(CaseFuzz, MutatedCasesSucceedOrThrowCaseError) {
  const unsigned seed = std::random_device{}();
  std::cout << "fuzz seed " << seed << "\n";
  RecordProperty("seed", std::to_string(seed));
  std::mt19937 rng(seed);
  const char* files[] = {"dambreak_small.toml", "hydrostatic.toml", "dambreak_2d.toml",
                         "textbook_dambreak.toml"};
  int parsed = 0, rejected = 0;
  const auto start = std::chrono::steady_clock::now();
  for (const char* file : files) {
    const std::string original = read_text(case_path(file));
    ASSERT_FALSE(original.empty()) << file;
    for (int trial = 0; trial < 2500; ++trial) {
      std::string text = original;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int e = 0; e < edits; ++e) mutate(text, rng);
      try {
        // The limit keeps a mutated spacing from asking for millions of particles.
        parse_case_limited(text, file, {}, 200000);
        ++parsed;
      } catch (const CaseError&) {
        ++rejected;
      } catch (const std::exception& e) {
        FAIL() << "seed " << seed << ", " << file << " trial " << trial << ": " << e.what()
               << "\n--- text ---\n"
               << text;
      }
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "fuzz: " << parsed << " parsed, " << rejected << " rejected in " << seconds
            << " s\n";
  EXPECT_GT(parsed, 0);
  EXPECT_GT(rejected, 0);
}

}  // namespace
}  // namespace mps
