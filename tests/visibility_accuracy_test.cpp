// How accurate the visible ratio is with the default sampling (a 20 x 20 pass, then 40 x 40 rays
// over the target's projection when the first disagrees), against a dense reference (320 x 320,
// every sample), over seeded random partial occlusions of targets from 2 cm to 1 m, 0.5 m to 6 m away.
#include <catch2/catch.hpp>

#include <cmath>
#include <iostream>
#include <random>
#include <atomic>
#include <chrono>
#include <optional>
#include <set>
#include <thread>

#include "queries/geometry.hpp"
#include "vantage/engine.hpp"
#include "vantage/error.hpp"
#include "world/scene.hpp"
#include "vantage/sdk/testing/scene_builder.hpp"

using namespace vantage;
using vantage::core::Entity;

namespace {
Entity object(const std::string& id, Shape shape, const Pose& pose) {
  Entity e;
  e.id = id;
  e.shape = std::move(shape);
  e.pose = pose;
  return e;
}
// A bare robot sensor at the origin, looking along x: the viewer of these tests.
Entity camera() {
  Entity e;
  e.id = "CAM";
  e.kind = EntityKind::Robot;
  e.agent_spec = AgentSpec{};
  return e;
}
}  // namespace

TEST_CASE("the default sampling measures the visible ratio within 0.01 of a dense reference", "[visibility]") {
  core::Scene scene;
  core::Geometry geometry(scene);
  scene.add(camera());
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> unit(0, 1);
  double worst = 0, sum = 0;
  int cases = 0;
  for (int i = 0; i < 40; ++i) {
    const double size = 0.02 * std::pow(50.0, unit(rng));  // 2 cm to 1 m
    const double distance = std::max(0.5, size * 2) + 5.5 * unit(rng);
    const double yaw = 360 * unit(rng);
    scene.add(object("T", sdk::BoxShape{Vec3(size, size * (0.5 + unit(rng)), size)},
                     sdk::testing::poseAt({distance, 0, 1.0}, {0, 0, yaw})));
    // An occluder halfway, its edge somewhere across the target's projection.
    const double at = 0.5 * distance;
    const double edge = (unit(rng) - 0.5) * size * at / distance;
    scene.add(object("OCC", sdk::CylinderShape{0.5 * distance, 2 * distance},
                     sdk::testing::poseAt({at, edge - 0.5 * distance, 1.0})));
    geometry.sync();
    const auto eyes = *geometry.viewpoint("CAM", sdk::ViewKind::Eyes);
    geometry.setSamplesPerAxis(40);
    const double sampled = geometry.visibility("CAM", eyes, "T", 0.5).ratio;
    geometry.setSamplesPerAxis(320);
    // Every sample of the dense grid, no coarse pass.
    const double reference = geometry.visibility("CAM", eyes, "T", 0.5, core::QueryMode{true, true}).ratio;
    const double error = std::abs(sampled - reference);
    worst = std::max(worst, error);
    sum += error;
    ++cases;
    scene.remove("T");
    scene.remove("OCC");
  }
  std::cout << "visibility sampling, 40 x 40 against 320 x 320 over " << cases << " cases: mean error " << sum / cases
            << ", worst " << worst << "\n";
  CHECK(worst < 0.01);
  CHECK(sum / cases < 0.003);
}

TEST_CASE("refining only near the threshold keeps every decision and moves shares by a few hundredths", "[visibility]") {
  // The cases of the accuracy test, each evaluated with the full grid whenever the coarse
  // samples disagree and with it only near the threshold: the same status every time, the
  // share within 0.03, and fewer rays in all.
  core::Scene scene;
  core::Geometry geometry(scene);
  scene.add(camera());
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> unit(0, 1);
  std::uint64_t rays_always = 0, rays_near = 0;
  int coarse_only = 0;
  for (int i = 0; i < 60; ++i) {
    const double size = 0.02 * std::pow(50.0, unit(rng));
    const double distance = std::max(0.5, size * 2) + 5.5 * unit(rng);
    scene.add(object("T", sdk::BoxShape{Vec3(size, size * (0.5 + unit(rng)), size)},
                     sdk::testing::poseAt({distance, 0, 1.0}, {0, 0, 360 * unit(rng)})));
    const double at = 0.5 * distance;
    const double edge = (unit(rng) - 0.5) * size * at / distance;
    scene.add(object("OCC", sdk::CylinderShape{0.5 * distance, 2 * distance},
                     sdk::testing::poseAt({at, edge - 0.5 * distance, 1.0})));
    geometry.sync();
    const auto eyes = *geometry.viewpoint("CAM", sdk::ViewKind::Eyes);
    const double threshold = 0.3 + 0.4 * unit(rng);
    const core::QueryMode scratch{false, true};
    geometry.setRefineWithin(1.0);
    std::uint64_t before = geometry.rays().raysCast();
    const auto always = geometry.visibility("CAM", eyes, "T", threshold, scratch);
    rays_always += geometry.rays().raysCast() - before;
    geometry.setRefineWithin(0.15);
    before = geometry.rays().raysCast();
    const auto near = geometry.visibility("CAM", eyes, "T", threshold, scratch);
    const std::uint64_t cast = geometry.rays().raysCast() - before;
    rays_near += cast;
    coarse_only += near.samples < always.samples;  // its samples: the coarse grid's
    INFO("case " << i << ": threshold " << threshold << ", share " << always.ratio << " (full grid) " << near.ratio);
    CHECK(near.status == always.status);
    CHECK(std::abs(near.ratio - always.ratio) < 0.03);
    CHECK(near.occluders.empty() == always.occluders.empty());
    scene.remove("T");
    scene.remove("OCC");
  }
  CHECK(coarse_only > 10);  // the coarse pass decided on its own that often
  CHECK(rays_near < rays_always);
}

TEST_CASE("a refinement margin outside 0 to 1 is refused, naming the setting", "[visibility]") {
  Engine engine;
  VisibilitySampling sampling;
  for (const double bad : {-0.1, 1.5, std::nan("")}) {
    sampling.refine_within = bad;
    try {
      engine.setVisibilitySampling(sampling);
      FAIL("accepted " << bad);
    } catch (const UsageError& e) {
      CHECK(std::string(e.what()).find("visibility.refine_within") != std::string::npos);
    }
  }
  sampling.refine_within = 0.15;
  CHECK_NOTHROW(engine.setVisibilitySampling(sampling));
}

TEST_CASE("the full grid reuses the coarse pass's rays and measures what every sample of it measures", "[visibility]") {
  // A target half behind an occluder: the 20 x 20 pass disagrees, so the 40 x 40 grid is
  // traced; the coarse samples are samples of that grid, so it costs fewer scene rays than
  // the 1,600 of its cells, and its ratio is the one the naive trace of all 1,600 gives.
  core::Scene scene;
  core::Geometry geometry(scene);
  scene.add(camera());
  scene.add(object("T", sdk::BoxShape{Vec3(0.3, 0.3, 0.3)}, sdk::testing::poseAt({3, 0, 1.0})));
  scene.add(object("OCC", sdk::BoxShape{Vec3(0.1, 0.4, 1.0)}, sdk::testing::poseAt({1.5, -0.2, 1.0})));
  geometry.sync();
  geometry.setSamplesPerAxis(40);
  const auto eyes = *geometry.viewpoint("CAM", sdk::ViewKind::Eyes);
  const std::uint64_t before = geometry.rays().raysCast();
  const auto v = geometry.visibility("CAM", eyes, "T", 0.5, core::QueryMode{false, true});
  const std::uint64_t cast = geometry.rays().raysCast() - before;
  const auto want = geometry.visibility("CAM", eyes, "T", 0.5, core::QueryMode{true, true});
  INFO("ratio " << v.ratio << " over " << v.samples << " samples, naive " << want.ratio << " over " << want.samples
                << "; " << cast << " rays");
  REQUIRE(want.ratio > 0.2);
  REQUIRE(want.ratio < 0.8);
  CHECK(v.samples == want.samples);  // the full grid's samples of the target
  CHECK(std::abs(v.ratio - want.ratio) < 1e-9);
  // 400 coarse rays, then at most the 1,200 cells the coarse pass left, plus target-alone tests
  // for the rays the occluder stopped (the hidden share of the target), give or take a row.
  CHECK(cast <= 400 + 1200 + static_cast<std::uint64_t>((1.0 - want.ratio) * want.samples) + 40);
}

TEST_CASE("a view kept from its last evaluation follows occluders that move, come and go", "[visibility]") {
  // Occluders wander across the line of sight, one or two at a time, and sometimes leave the
  // scene or come back; after each motion the kept view must say what a view traced from
  // scratch says.
  core::Scene scene;
  core::Geometry kept(scene);
  scene.add(camera());
  scene.add(object("T", sdk::BoxShape{Vec3(0.3, 0.3, 0.3)}, sdk::testing::poseAt({3, 0, 1.0})));
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> y(-0.5, 0.5), x(0.8, 2.5);
  const std::vector<std::string> occluders{"A", "B", "C"};
  for (const auto& id : occluders)
    scene.add(object(id, sdk::BoxShape{Vec3(0.1, 0.2, 0.5)}, sdk::testing::poseAt({x(rng), 2 + y(rng), 1.0})));
  int partly = 0, recast_fewer = 0;
  for (int step = 0; step < 120; ++step) {
    const std::string& id = occluders[std::uniform_int_distribution<std::size_t>(0, 2)(rng)];
    if (step % 17 == 16 && scene.contains(id)) scene.remove(id);
    else if (!scene.contains(id)) scene.add(object(id, sdk::BoxShape{Vec3(0.1, 0.2, 0.5)}, sdk::testing::poseAt({x(rng), y(rng), 1.0})));
    else scene.setPose(id, sdk::testing::poseAt({x(rng), 0.6 * y(rng), 1.0}));
    kept.sync();
    const auto eyes = *kept.viewpoint("CAM", sdk::ViewKind::Eyes);
    const std::uint64_t before = kept.rays().raysCast();
    const auto v = kept.visibility("CAM", eyes, "T", 0.5);
    const std::uint64_t cast = kept.rays().raysCast() - before;
    core::Geometry fresh(scene);
    fresh.sync();
    const auto want = fresh.visibility("CAM", eyes, "T", 0.5, core::QueryMode{true, true});
    INFO("step " << step << ": ratio " << v.ratio << ", from scratch " << want.ratio);
    CHECK(v.status == want.status);
    CHECK(std::abs(v.ratio - want.ratio) < 0.01);
    std::set<std::string> a, b;
    for (const auto& [occ, share] : v.occluders) a.insert(occ);
    for (const auto& [occ, share] : want.occluders)
      if (share > 0.01) b.insert(occ);
    for (const auto& occ : b) CHECK(a.count(occ) == 1);
    partly += want.ratio > 0.05 && want.ratio < 0.95;
    recast_fewer += cast < 400;
  }
  CHECK(partly > 20);        // the occluders did cross the view
  CHECK(recast_fewer > 20);  // and many motions needed only some of the rays again
}

TEST_CASE("the paper's fixed pixel grid: right for targets of many pixels, blind to small far ones", "[visibility]") {
  core::Scene scene;
  core::Geometry geometry(scene);
  scene.add(camera());
  // A 40 cm box 2 m ahead, its left half behind a wall; a 1 cm bead 8 m away, in the open.
  scene.add(object("BOX", sdk::BoxShape{Vec3(0.4, 0.4, 0.4)}, sdk::testing::poseAt({2, 0, 1.0})));
  scene.add(object("WALL", sdk::BoxShape{Vec3(0.02, 0.5, 2.0)}, sdk::testing::poseAt({1.2, 0.25, 1.0})));
  scene.add(object("BEAD", sdk::SphereShape{0.005}, sdk::testing::poseAt({8, -1.5, 1.0})));
  geometry.sync();
  const auto eyes = *geometry.viewpoint("CAM", sdk::ViewKind::Eyes);
  const auto window = geometry.visibility("CAM", eyes, "BOX", 0.5);
  geometry.setPixelGrid(320, 240);
  const auto grid = geometry.visibility("CAM", eyes, "BOX", 0.5);
  INFO("window " << window.ratio << ", grid " << grid.ratio << " over " << grid.samples << " pixels");
  CHECK(window.ratio > 0.3);
  CHECK(window.ratio < 0.7);
  CHECK(std::abs(grid.ratio - window.ratio) < 0.05);
  CHECK(grid.samples > 100);
  CHECK(grid.samples > window.samples);  // a near box covers many pixels; the window gives every target ~1,600 rays
  const auto bead = geometry.visibility("CAM", eyes, "BEAD", 0.5);
  CHECK(bead.samples < 3);  // under a pixel: the grid barely sees it
  geometry.setPixelGrid(0, 0);
  const auto bead_window = geometry.visibility("CAM", eyes, "BEAD", 0.5);
  CHECK(bead_window.status == sdk::Visibility::Status::Seen);
  CHECK(bead_window.samples > 100);  // the window gives it its full share of rays
}

TEST_CASE("kept views stay within their memory bound, dropping the least recently used, answers unchanged",
          "[visibility]") {
  // Thirty targets in a row behind a moving occluder, viewed again and again: a geometry
  // whose kept views may hold a quarter of what they need gives the same answers as one
  // without a bound, holds no more than its bound, and traces the dropped views anew.
  core::Scene scene;
  core::Geometry unbounded(scene), bounded(scene);
  scene.add(camera());
  std::vector<std::string> targets;
  for (int i = 0; i < 30; ++i) {
    targets.push_back("T" + std::to_string(i));
    scene.add(object(targets.back(), sdk::BoxShape{Vec3(0.1, 0.1, 0.1)},
                     sdk::testing::poseAt({3.0, -1.5 + 0.1 * i, 1.0 + 0.02 * (i % 3)})));
  }
  scene.add(object("OCC", sdk::BoxShape{Vec3(0.05, 0.4, 0.4)}, sdk::testing::poseAt({1.5, -0.6, 1.0})));
  auto sweep = [&](core::Geometry& g) {
    g.sync();
    const auto eyes = *g.viewpoint("CAM", sdk::ViewKind::Eyes);
    std::vector<double> ratios;
    for (const auto& t : targets) ratios.push_back(g.visibility("CAM", eyes, t, 0.5).ratio);
    return ratios;
  };
  (void)sweep(unbounded);
  const std::size_t needed = unbounded.keptViews().stats().bytes;
  bounded.keptViews().setLimit(needed / 4);
  for (int step = 0; step < 6; ++step) {
    scene.setPose("OCC", sdk::testing::poseAt({1.5, -0.6 + 0.2 * step, 1.0}));
    const auto want = sweep(unbounded), got = sweep(bounded);
    for (std::size_t i = 0; i < want.size(); ++i) CHECK(std::abs(got[i] - want[i]) < 1e-9);
    CHECK(bounded.keptViews().stats().bytes <= needed / 4);
  }
  const auto stats = bounded.keptViews().stats();
  INFO(stats.views << " views in " << stats.bytes << " bytes of " << needed / 4 << ", " << stats.evictions
                   << " evictions, " << stats.misses_after_eviction << " misses");
  CHECK(stats.views < targets.size());
  CHECK(stats.evictions > 0);
  CHECK(stats.misses_after_eviction > 0);
  CHECK(unbounded.keptViews().stats().evictions == 0);
}

TEST_CASE("kept views: a view leased by one query waits for it, others run alongside", "[visibility]") {
  core::KeptViews views;
  const core::KeptViews::Key a{"CAM", "A", 0, 60, 45, ""}, b{"CAM", "B", 0, 60, 45, ""};
  std::optional<core::KeptViews::Lease> first(views.lease(a));
  (*first)->cells.push_back(1);
  std::thread other([&] { views.lease(b)->cells.push_back(2); });  // another view: not held up
  other.join();
  std::size_t seen = 0;
  std::thread same([&] { seen = views.lease(a)->cells.size(); });  // the same view: waits for the first
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  (*first)->cells.push_back(3);
  first.reset();
  same.join();
  CHECK(seen == 2);  // it saw the first lease's view whole, never half-written
  CHECK(views.stats().views == 2);
  CHECK(views.stats().leases == 3);
}

TEST_CASE("the field test agrees with the angles of its definition, for fields narrower and wider than a half turn",
          "[visibility]") {
  // Inside a rectangle field: azimuth atan2(y, x) within half the horizontal angle and
  // elevation atan2(z, hypot(x, y)) within half the vertical; inside a cone: the angle from
  // the axis within half its aperture. Directions near a boundary (within 1e-6 rad) are
  // skipped: there the two roundings may differ.
  std::mt19937 rng(41);
  std::normal_distribution<double> g(0, 1);
  int checked = 0;
  for (const double h : {30.0, 120.0, 179.0, 180.0, 200.0, 270.0, 359.0, 360.0})
    for (const double v : {20.0, 90.0, 180.0}) {
      for (const auto shape : {sdk::ViewField::Shape::Rectangle, sdk::ViewField::Shape::Cone}) {
        const sdk::ViewField field{shape, h, v};
        const core::FieldTest test(field);
        const double half_h = 0.5 * h * M_PI / 180, half_v = 0.5 * v * M_PI / 180;
        for (int i = 0; i < 4000; ++i) {
          const Vec3 d = Vec3(g(rng), g(rng), g(rng)).normalized();
          bool inside = false;
          double margin = 0;
          if (shape == sdk::ViewField::Shape::Cone) {
            const double off = std::acos(std::clamp(d.x(), -1.0, 1.0));
            inside = off <= half_h;
            margin = std::abs(off - half_h);
          } else {
            const double az = std::abs(std::atan2(d.y(), d.x())), el = std::abs(std::atan2(d.z(), std::hypot(d.x(), d.y())));
            inside = az <= half_h && el <= half_v;
            margin = std::min(std::abs(az - half_h), std::abs(el - half_v));
          }
          if (margin < 1e-6) continue;
          INFO("field " << h << " x " << v << (shape == sdk::ViewField::Shape::Cone ? " cone" : " rectangle") << ", direction "
                        << d.transpose());
          CHECK(test.contains(d) == inside);
          ++checked;
        }
      }
    }
  CHECK(checked > 150000);
}

TEST_CASE("a kept view's sums follow its cells as samples change what they met", "[visibility]") {
  core::KeptView view;
  view.reset(4);
  view.set(0, core::KeptView::kSeen, 0.5);
  view.set(1, core::KeptView::kSeen, 0.25);
  const std::uint16_t box = view.hiddenBy("BOX");
  view.set(2, box, 0.125);
  view.set(3, core::KeptView::kOutside, 1.0);
  CHECK(view.hiddenBy("BOX") == box);  // one code per occluder
  CHECK(view.weight_by[core::KeptView::kSeen - core::KeptView::kOutside] == 0.75);
  CHECK(view.count_by[box - core::KeptView::kOutside] == 1);
  // The box moves away: its sample is seen now; the box's kind is empty and weighs exactly 0.
  view.set(2, core::KeptView::kSeen, 0.125);
  CHECK(view.count_by[box - core::KeptView::kOutside] == 0);
  CHECK(view.weight_by[box - core::KeptView::kOutside] == 0.0);
  CHECK(view.weight_by[core::KeptView::kSeen - core::KeptView::kOutside] == 0.875);
  CHECK(view.count_by[0] == 1);
  CHECK(view.weight_by[0] == 1.0);
  view.set(3, core::KeptView::kMissed, 1.0);
  CHECK(view.count_by[0] == 0);
  CHECK(view.cells[3] == core::KeptView::kMissed);
}

TEST_CASE("a view kept across turns of the eye says what a view traced from scratch says, for fewer rays",
          "[visibility]") {
  // The camera stays where it is and turns, left and right, up and down, across targets half
  // behind an occluder: samples leave the field and come back. After each turn the kept view
  // (its rays kept, the field moved over them) must say what a view traced anew says.
  core::Scene scene;
  core::Geometry kept(scene);
  scene.add(camera());
  const std::vector<std::string> targets{"A", "B", "C"};
  scene.add(object("A", sdk::BoxShape{Vec3(0.3, 0.3, 0.3)}, sdk::testing::poseAt({3, 0.8, 1.0})));
  scene.add(object("B", sdk::CylinderShape{0.15, 0.4}, sdk::testing::poseAt({2.5, -1.0, 1.2})));
  scene.add(object("C", sdk::SphereShape{0.2}, sdk::testing::poseAt({4, 0, 0.6})));
  scene.add(object("OCC", sdk::BoxShape{Vec3(0.1, 0.5, 1.0)}, sdk::testing::poseAt({1.5, 0.3, 1.0})));
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> yaw(-60, 60), pitch(-25, 25);
  kept.sync();
  // Turned about its eye, as a gaze or a pan-tilt head turns it: the base swings round the eye.
  const Vec3 eye = kept.viewpoint("CAM", sdk::ViewKind::Eyes)->pose.translation();
  const Vec3 base = scene.entity("CAM").pose.translation();
  std::uint64_t kept_rays = 0, scratch_rays = 0;
  int partial = 0, compared = 0;
  for (int step = 0; step < 80; ++step) {
    scene.setPose("CAM", Pose(Eigen::Translation3d(eye) * Eigen::AngleAxisd(yaw(rng) * M_PI / 180, Vec3::UnitZ()) *
                              Eigen::AngleAxisd(pitch(rng) * M_PI / 180, Vec3::UnitY()) * Eigen::Translation3d(base - eye)));
    kept.sync();
    for (const auto kind : {sdk::ViewKind::Eyes, sdk::ViewKind::Attention}) {
      const auto view = *kept.viewpoint("CAM", kind);
      REQUIRE((view.pose.translation() - eye).norm() < 1e-9);
      for (const auto& id : targets) {
        std::uint64_t before = kept.rays().raysCast();
        const auto v = kept.visibility("CAM", view, id, 0.5);
        kept_rays += kept.rays().raysCast() - before;
        before = kept.rays().raysCast();
        const auto want = kept.visibility("CAM", view, id, 0.5, core::QueryMode{false, true});
        scratch_rays += kept.rays().raysCast() - before;
        INFO("step " << step << ", " << id << ": kept " << v.ratio << " in field " << v.in_field << ", from scratch "
                     << want.ratio << " in field " << want.in_field);
        CHECK(v.status == want.status);
        CHECK(std::abs(v.ratio - want.ratio) < 0.01);
        CHECK(std::abs(v.in_field - want.in_field) < 0.01);
        partial += want.in_field > 0.05 && want.in_field < 0.95;
        ++compared;
      }
    }
  }
  CHECK(compared == 480);
  CHECK(partial > 30);  // targets half in the field, half out: the turns matter
  CHECK(kept_rays < scratch_rays / 2);
}
