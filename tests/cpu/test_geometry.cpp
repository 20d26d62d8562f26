// Geometry of case files: [[solid]] and [[fluid]] tables, the tank as a solid, body ids,
// subtraction of solids from fluid, and the bad geometry refused before anything runs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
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

// FNV-1a over every field's bytes, in the field list's order.
std::uint64_t particle_hash(const ParticleSet& p) {
  std::uint64_t h = 1469598103934665603ull;
  for_each_field(
      [&](const char* name, const auto& a) {
        // added after those hashes were taken (the continuity model's; zero as generated)
        if (std::string(name) == "compression") return;
        const auto* bytes = reinterpret_cast<const unsigned char*>(a.data());
        for (std::size_t i = 0; i < a.size() * sizeof(a[0]); ++i) {
          h ^= bytes[i];
          h *= 1099511628211ull;
        }
      },
      p);
  return h;
}

// The shipped [tank]/[fluid] cases give the particles the box generator gave before the
// geometry module (hashes of main at 7b35001, single precision, every field).
TEST(Geometry, ShippedTankCasesAreBitIdenticalToTheBoxGenerator) {
  struct Expected {
    const char* file;
    std::size_t count;
    std::uint64_t hash;
  };
  const Expected cases[] = {
      {"dambreak.toml", 225472, 0x187600825a90e69bull},
      {"dambreak_2d.toml", 1538, 0x8b612ed7b16a4d35ull},
      {"dambreak_small.toml", 14588, 0xd8c34ce229b058fbull},
      {"hydrostatic.toml", 7448, 0xe6226f68e96568a3ull},
      {"textbook_dambreak.toml", 19136, 0x4edae82061fda64bull},
  };
#ifdef MPS_DOUBLE
  GTEST_SKIP() << "the reference hashes are of single-precision particles";
#endif
  for (const Expected& e : cases) {
    const Case c = load_case(case_path(e.file));
    EXPECT_EQ(c.particles.size(), e.count) << e.file;
    EXPECT_EQ(particle_hash(c.particles), e.hash) << e.file;
    for (real x : c.particles.compression) ASSERT_EQ(x, real(0)) << e.file;
    EXPECT_EQ(c.body_names, std::vector<std::string>{"tank"}) << e.file;
  }
}

const std::string kHead = R"([case]
name = "geo"
dim = 3

[particles]
spacing = 0.01

[physics]
sound_speed = 10
gravity = [0, 0, -9.81]

[time]
end = 0.1
)";

const std::string kTankBox = kHead + R"(
[tank]
interior = [0.3, 0.1, 0.2]

[fluid]
origin = [0.0, 0.0, 0.0]
size = [0.095, 0.095, 0.145]
)";

// The same tank and water as kTankBox, as a solid named "tank" and a [[fluid]] table:
// inner faces at -l0/2 and (n - 1/2) l0, walls 3 layers thick, open top.
const std::string kTankSolids = kHead + R"(
[[solid]]
name = "tank"
shape = "box"
kind = "wall"
origin = [-0.005, -0.005, -0.005]
size = [0.3, 0.1, 0.2]
open_top = true

[[fluid]]
shape = "box"
origin = [0.0, 0.0, 0.0]
size = [0.095, 0.095, 0.145]
)";

TEST(Geometry, TankAsASolidEqualsTheTankSection) {
  const Case a = parse_case(kTankBox, "a.toml");
  const Case b = parse_case(kTankSolids, "b.toml");
  ASSERT_EQ(a.particles.size(), b.particles.size());
  EXPECT_EQ(particle_hash(a.particles), particle_hash(b.particles));
  EXPECT_EQ(b.body_names, std::vector<std::string>{"tank"});
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(a.physics.domain_min[k], b.physics.domain_min[k], 1e-12) << k;
  }
}

// Water below a level fills the tank: 30 x 10 x 10 points below z = 0.095.
TEST(Geometry, FluidBelowALevelFillsTheTank) {
  const std::string text = kHead + R"(
[tank]
interior = [0.3, 0.1, 0.2]

[[fluid]]
below = 0.095
velocity = [0.5, 0, 0]
)";
  const Case c = parse_case(text, "below.toml");
  EXPECT_EQ(c.particles.count(kFluid), 3000u);
  for (std::size_t i = 0; i < c.particles.size(); ++i)
    if (c.particles.type[i] == kFluid) {
      EXPECT_FLOAT_EQ(c.particles.velocity[i].x, 0.5f);
      EXPECT_LE(c.particles.position[i].z, 0.0951f);
    }
}

// A filled box on the floor: its particles carry body 1, its volume is taken out of the
// water, its first layer is wall and the next two dummy, and no fluid particle is closer
// than one spacing to it.
TEST(Geometry, FilledBoxObstacleIsSubtractedFromTheFluidAndGetsBody1) {
  const std::string text = kHead + R"(
[tank]
interior = [0.3, 0.1, 0.2]

[[fluid]]
below = 0.145

[[solid]]
name = "block"
shape = "box"
origin = [0.095, -0.005, -0.005]
size = [0.06, 0.06, 0.08]
)";
  const Case c = parse_case(text, "block.toml");
  ASSERT_EQ(c.body_names, (std::vector<std::string>{"tank", "block"}));
  // The block holds 6 x 6 x 8 lattice points (x 0.10..0.15, y 0..0.05, z 0..0.07).
  std::size_t block = 0, block_wall = 0;
  for (std::size_t i = 0; i < c.particles.size(); ++i) {
    if (c.particles.body[i] != 1) continue;
    ++block;
    block_wall += c.particles.type[i] == kWall;
    EXPECT_NE(c.particles.type[i], kFluid);
  }
  EXPECT_EQ(block, 6u * 6u * 8u);  // every point is within 3 layers of a face
  // Wall: the points whose nearest face is half a spacing away (all but the 4 x 4 x 6 core).
  EXPECT_EQ(block_wall, 6u * 6u * 8u - 4u * 4u * 6u);
  EXPECT_EQ(c.particles.count(kFluid), 30u * 10u * 15u - 6u * 6u * 8u);
  const double l0 = 0.01;
  for (std::size_t i = 0; i < c.particles.size(); ++i) {
    if (c.particles.type[i] != kFluid) continue;
    for (std::size_t j = 0; j < c.particles.size(); ++j) {
      if (c.particles.body[j] != 1) continue;
      const Vec3 d = c.particles.position[i] - c.particles.position[j];
      EXPECT_GE(std::sqrt(double(norm2(d))), l0 * 0.999);
    }
  }
}

// A cylinder of radius 0.03 m through the water: no fluid inside r < R + l0/2, wall
// particles within one spacing inside the surface, dummies within three.
TEST(Geometry, CylinderLayersFollowTheSignedDistance) {
  const std::string text = kHead + R"(
[tank]
interior = [0.3, 0.1, 0.2]

[[fluid]]
below = 0.145

[[solid]]
name = "pile"
shape = "cylinder"
center = [0.15, 0.05, 0.1]
axis = [0, 0, 1]
radius = 0.03
length = 0.2
)";
  const Case c = parse_case(text, "pile.toml");
  const double l0 = 0.01, R = 0.03;
  std::size_t pile = 0;
  for (std::size_t i = 0; i < c.particles.size(); ++i) {
    const Vec3 r = c.particles.position[i];
    const double radial = std::hypot(double(r.x) - 0.15, double(r.y) - 0.05);
    if (c.particles.type[i] == kFluid) {
      EXPECT_GE(radial, R + 0.5 * l0 - 1e-6);
    }
    if (c.particles.body[i] != 1) continue;
    ++pile;
    const double depth = std::min(R - radial, std::min(double(r.z), 0.2 - double(r.z)));
    EXPECT_GT(depth, 0);
    EXPECT_LE(depth, (c.particles.type[i] == kWall ? 1 : 3) * l0 + 1e-6);
    if (c.particles.type[i] == kDummy) {
      EXPECT_GT(depth, l0 - 1e-6);
    }
  }
  EXPECT_GT(pile, 0u);
}

TEST(Geometry, TwoDimensionalCircleAndBodies) {
  const std::string text = R"([case]
name = "geo2"
dim = 2
[particles]
spacing = 0.01
[physics]
sound_speed = 10
gravity = [0, -9.81]
[time]
end = 0.1
[tank]
interior = [0.4, 0.3]
[[fluid]]
below = 0.195
[[solid]]
name = "disc"
shape = "sphere"
center = [0.2, 0.1]
radius = 0.04
[[solid]]
name = "post"
shape = "cylinder"
center = [0.3, 0.1]
radius = 0.02
)";
  const Case c = parse_case(text, "geo2.toml");
  EXPECT_EQ(c.body_names, (std::vector<std::string>{"tank", "disc", "post"}));
  std::size_t bodies[3] = {0, 0, 0};
  for (std::size_t i = 0; i < c.particles.size(); ++i) {
    EXPECT_EQ(c.particles.position[i].z, 0.0f);
    if (c.particles.type[i] != kFluid) ++bodies[c.particles.body[i]];
  }
  EXPECT_GT(bodies[1], bodies[2]);
  EXPECT_GT(bodies[2], 0u);
}

void expect_error(const std::string& text, const std::vector<std::string>& fragments) {
  testing::expect_case_error(text, "bad.toml", fragments);
}

// kHead has 13 lines; the tables below start at line 15.
const std::string kTank = kHead + R"(
[tank]
interior = [0.3, 0.1, 0.2]
)";  // lines 15-16

TEST(GeometryErrors, UnknownShape) {
  expect_error(kTank + "\n[[solid]]\nname = \"x\"\nshape = \"torus\"\n\n[[fluid]]\nbelow = 0.1\n",
               {"bad.toml:20:", "'solid.shape'", "\"torus\""});
}

TEST(GeometryErrors, MissingDimension) {
  expect_error(kTank +
                   "\n[[solid]]\nname = \"x\"\nshape = \"cylinder\"\ncenter = [0.1, 0.05, "
                   "0.1]\nradius = 0.02\n\n[[fluid]]\nbelow = 0.1\n",
               {"bad.toml:18:", "'solid.length'", "required key is missing"});
}

TEST(GeometryErrors, UnknownSolidKey) {
  expect_error(kTank +
                   "\n[[solid]]\nname = \"x\"\nshape = \"sphere\"\ncenter = [0.1, 0.05, "
                   "0.1]\nradius = 0.02\nradios = 3\n\n[[fluid]]\nbelow = 0.1\n",
               {"bad.toml:23:", "'solid.radios'", "unknown key"});
}

TEST(GeometryErrors, SolidOutsideTheDomain) {
  expect_error(kTank +
                   "\n[[solid]]\nname = \"far\"\nshape = \"sphere\"\ncenter = [5, 5, 5]\n"
                   "radius = 0.02\n\n[[fluid]]\nbelow = 0.1\n\n[domain]\nmin = [-1, -1, "
                   "-1]\nmax = [1, 1, 1]\n",
               {"bad.toml:19:", "'solid.name'", "wholly outside the domain"});
}

TEST(GeometryErrors, SolidThatGeneratesNothing) {
  // A sphere smaller than half a spacing between lattice points holds no point.
  expect_error(kTank +
                   "\n[[solid]]\nname = \"dot\"\nshape = \"sphere\"\ncenter = [0.105, 0.055, "
                   "0.105]\nradius = 0.002\n\n[[fluid]]\nbelow = 0.1\n",
               {"bad.toml:19:", "'solid.name'", "\"dot\" generates no particle"});
}

TEST(GeometryErrors, FluidRegionInsideASolidIsEmpty) {
  expect_error(kTank + R"(
[[solid]]
name = "block"
shape = "box"
origin = [0.095, -0.005, -0.005]
size = [0.06, 0.06, 0.08]

[[fluid]]
shape = "box"
origin = [0.1, 0.0, 0.0]
size = [0.04, 0.04, 0.06]
)",
               {"bad.toml:25:", "'fluid.shape'", "holds no lattice point"});
}

TEST(GeometryErrors, FluidBelowNeedsATank) {
  expect_error(kHead + "\n[[fluid]]\nbelow = 0.1\n", {"bad.toml:16:", "'fluid.below'", "tank"});
}

TEST(GeometryErrors, DuplicateSolidNameAndSecondTank) {
  const std::string sphere = "shape = \"sphere\"\ncenter = [0.1, 0.05, 0.1]\nradius = 0.02\n";
  expect_error(kTank + "\n[[solid]]\nname = \"a\"\n" + sphere + "\n[[solid]]\nname = \"a\"\n" +
                   sphere + "\n[[fluid]]\nbelow = 0.1\n",
               {"bad.toml:25:", "'solid.name'", "used twice"});
  expect_error(kTank + "\n[[solid]]\nname = \"tank\"\nkind = \"wall\"\n" + sphere +
                   "\n[[fluid]]\nbelow = 0.1\n",
               {"bad.toml:19:", "'solid.name'", "already the solid \"tank\""});
}

}  // namespace
}  // namespace mps

namespace mps {
namespace {

// An ASCII STL of the cube [0, s]^3, outward normals; drop_face removes one of its 12
// triangles (an open surface).
std::string cube_stl(double s, bool drop_face = false) {
  const double v[8][3] = {{0, 0, 0}, {s, 0, 0}, {s, s, 0}, {0, s, 0},
                          {0, 0, s}, {s, 0, s}, {s, s, s}, {0, s, s}};
  const int faces[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                            {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  std::string out = "solid cube\n";
  for (int f = drop_face ? 1 : 0; f < 12; ++f) {
    out += " facet normal 0 0 0\n  outer loop\n";
    for (int k = 0; k < 3; ++k) {
      const double* p = v[faces[f][k]];
      out += "   vertex " + std::to_string(p[0]) + " " + std::to_string(p[1]) + " " +
             std::to_string(p[2]) + "\n";
    }
    out += "  endloop\n endfacet\n";
  }
  return out + "endsolid cube\n";
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

const std::string kTankAndWater = kHead + R"(
[tank]
interior = [0.3, 0.2, 0.2]

[[fluid]]
below = 0.145
)";

// A cube is exact as a mesh (the nearest triangle gives the distance to the nearest
// face), so an STL cube, rotated 90 degrees about z and moved back into place, gives the
// particles of the same box solid bit for bit.
TEST(GeometryStl, RotatedCubeEqualsTheBoxSolid) {
  const std::string stl = write_temp("cube.stl", cube_stl(100));  // millimetres
  const Case box = parse_case(kTankAndWater + R"(
[[solid]]
name = "cube"
shape = "box"
origin = [0.095, 0.045, -0.005]
size = [0.1, 0.1, 0.1]
)",
                              "box.toml");
  const Case mesh = parse_case(kTankAndWater +
                                   "\n[[solid]]\nname = \"cube\"\nshape = \"stl\"\n"
                                   "file = \"" +
                                   stl +
                                   "\"\nunits = 0.001\n"
                                   "rotate = [0, 0, 1, 90]\n"
                                   "translate = [0.195, 0.045, -0.005]\n",
                               "mesh.toml");
  ASSERT_GT(box.particles.size(), 0u);
  EXPECT_EQ(box.particles.size(), mesh.particles.size());
  EXPECT_EQ(particle_hash(box.particles), particle_hash(mesh.particles));
}

// The shipped 64-segment cylinder (radius 50 mm, off the true circle by 0.06 mm at most)
// against the analytic cylinder: the same particles but for points within that sliver.
TEST(GeometryStl, ShippedCylinderMatchesTheAnalyticCylinder) {
  const std::string stl = case_path("stl/cylinder.stl");
  const std::string common = "name = \"pile\"\n";
  const Case mesh =
      parse_case(kTankAndWater + "\n[[solid]]\n" + common + "shape = \"stl\"\nfile = \"" + stl +
                     "\"\nunits = 0.001\ntranslate = [0.152, 0.101, -0.005]\n",
                 "mesh.toml");
  const Case exact = parse_case(kTankAndWater + "\n[[solid]]\n" + common +
                                    "shape = \"cylinder\"\ncenter = [0.152, 0.101, 0.145]\n"
                                    "radius = 0.05\nlength = 0.3\n",
                                "exact.toml");
  auto body = [](const Case& c, std::int8_t type) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < c.particles.size(); ++i)
      n += c.particles.body[i] == 1 && c.particles.type[i] == type;
    return n;
  };
  for (const std::int8_t t : {kWall, kDummy}) {
    const double a = double(body(exact, t)), b = double(body(mesh, t));
    EXPECT_GT(a, 0);
    EXPECT_NEAR(b, a, 0.01 * a) << "type " << int(t);
  }
  const double fa = double(exact.particles.count(kFluid)),
               fb = double(mesh.particles.count(kFluid));
  EXPECT_NEAR(fb, fa, 0.002 * fa);
}

TEST(GeometryStl, OpenSurfaceIsRefused) {
  const std::string stl = write_temp("open.stl", cube_stl(0.1, true));
  expect_error(
      kTankAndWater + "\n[[solid]]\nname = \"c\"\nshape = \"stl\"\nfile = \"" + stl + "\"\n",
      {"bad.toml:24:", "'solid.file'", "not a closed", "3 edge(s) with no opposite edge"});
}

TEST(GeometryStl, MissingAndNonStlFilesAreRefused) {
  expect_error(kTankAndWater + "\n[[solid]]\nname = \"c\"\nshape = \"stl\"\nfile = \"nope.stl\"\n",
               {"bad.toml:24:", "'solid.file'", "cannot open"});
  const std::string junk = write_temp("junk.stl", "hello");
  expect_error(
      kTankAndWater + "\n[[solid]]\nname = \"c\"\nshape = \"stl\"\nfile = \"" + junk + "\"\n",
      {"bad.toml:24:", "neither binary STL"});
}

}  // namespace
}  // namespace mps
