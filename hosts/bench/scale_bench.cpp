#include "scale_bench.hpp"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <string>

#include "vantage/deployment.hpp"
#include "vantage/sdk/testing/scene_builder.hpp"

namespace vantage::bench {
namespace {

using sdk::testing::poseAt;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Size {
  int objects = 0;
  double load_s = 0, step_s = 0;
  std::size_t facts = 0;
  double total() const { return load_s + step_s; }
};

// Tables 2 m apart on a square floor, nine cups on each, a human and a robot at a corner
// looking across: every relation has work on every object.
Size measure(int n, const EngineOptions& options) {
  Size s;
  s.objects = n;
  Engine engine(Deployment{}, options);
  const auto start = Clock::now();
  AgentSpec human;
  human.id = "ACHILE";
  human.pose = poseAt({-2.0, -2.0, 0.0}, {0, 0, 45});
  engine.addAgent(human);
  AgentSpec robot;
  robot.id = "JIDO";
  robot.kind = EntityKind::Robot;
  robot.pose = poseAt({-2.0, -1.0, 0.0}, {0, 0, 45});
  engine.addAgent(robot);
  const int tables = std::max(1, n / 10);
  const int side = static_cast<int>(std::ceil(std::sqrt(tables)));
  int placed = 0;
  for (int t = 0; t < tables; ++t) {
    const double tx = (t % side) * 2.0, ty = (t / side) * 2.0;
    engine.addObject({"T" + std::to_string(t), sdk::BoxShape{Vec3(1.2, 0.8, 0.05)}, poseAt({tx, ty, 0.725}), false});
    for (int j = 0; j < 9 && placed < n; ++j, ++placed)
      engine.addObject({"O" + std::to_string(placed), sdk::BoxShape{Vec3(0.08, 0.08, 0.1)},
                        poseAt({tx - 0.45 + (j % 3) * 0.45, ty - 0.25 + (j / 3) * 0.25, 0.80})});
  }
  s.load_s = since(start);
  const auto step = Clock::now();
  engine.step(0.0);
  s.step_s = since(step);
  for (const auto& m : engine.models()) s.facts += engine.facts(m).size();
  return s;
}

}  // namespace

bool runScaleBench(const std::vector<int>& sizes, const EngineOptions& options, std::ostringstream& md) {
  std::vector<Size> rows;
  bool ok = true;
  for (int n : sizes) {
    const Size s = measure(n, options);
    rows.push_back(s);
    std::cout << "scale " << std::setw(6) << n << " objects: load " << std::fixed << std::setprecision(2) << s.load_s
              << " s, first step " << s.step_s << " s, " << s.facts << " facts\n";
    if (n <= 20000 && s.total() >= 30.0) ok = false;
  }
  // The growth exponent k of t ~ n^k between successive sizes, and t / (n log n) against the
  // smallest size's: flat for O(n log n), growing like n for O(n^2).
  md << "| objects (and n/10 tables) | load (s) | first step (s) | total (s) | facts | exponent from the previous size | total / (n log n), smallest = 1 |\n"
     << "| --- | --- | --- | --- | --- | --- | --- |\n";
  const double base = rows.front().total() / (rows.front().objects * std::log(rows.front().objects));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Size& r = rows[i];
    std::string exponent = "-";
    if (i > 0) {
      std::ostringstream e;
      e << std::fixed << std::setprecision(2)
        << std::log(r.total() / rows[i - 1].total()) / std::log(double(r.objects) / rows[i - 1].objects);
      exponent = e.str();
    }
    md << std::fixed << std::setprecision(2) << "| " << r.objects << " | " << r.load_s << " | " << r.step_s << " | "
       << r.total() << " | " << r.facts << " | " << exponent << " | "
       << r.total() / (r.objects * std::log(r.objects)) / base << " |\n";
  }
  // Least squares over every size: one exponent for the whole range.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& r : rows) {
    const double x = std::log(r.objects), y = std::log(r.total());
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const double k = rows.size() > 1 ? (rows.size() * sxy - sx * sy) / (rows.size() * sxx - sx * sx) : 0.0;
  md << "\nFitted over every size: total time ~ n^" << std::fixed << std::setprecision(2) << k
     << " (n log n over this range fits as about n^1.1; n^2 as 2).\n";
  std::cout << "scale: total time ~ n^" << std::fixed << std::setprecision(2) << k << "; 20,000 objects in under 30 s: "
            << (ok ? "met" : "missed") << "\n";
  return ok;
}

}  // namespace vantage::bench
