// Visibility by window sampling, with kept views (formulas 1 to 3 of the paper, computed
// by ray casting): the path every perspective relation takes.
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "queries/geometry.hpp"
#include "queries/visibility/tally.hpp"

namespace vantage::core {

void Geometry::traceSamples(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                            const sdk::Aabb& box, const Sampling& sampling, KeptView& entry, const Known* known) const {
  const Vec3 eye = from.pose.translation();
  const Eigen::Matrix3d to_view = from.pose.linear().transpose();
  entry.reset(sampling.directions.size());
  const FieldTest field(from.field);
  std::vector<std::uint32_t> in_view, out_of_view;
  for (std::uint32_t k = 0; k < sampling.directions.size(); ++k) {
    const int was = known ? known->result[k] : Known::kUnknown;
    if (was == Known::kUnknown) {
      (field.contains(to_view * sampling.directions[k]) ? in_view : out_of_view).push_back(k);
    } else if (was == Known::kOutside) {
      entry.set(k, KeptView::kOutside, sampling.weights[k]);
    } else if (was >= 0) {
      entry.set(k, was == 0 ? KeptView::kSeen : entry.hiddenBy(known->occluders[static_cast<std::size_t>(was) - 1]),
                sampling.weights[k]);
    }
  }

  // A ray stopped beyond where it leaves the target's box, or that misses the box, does not
  // meet the target either: a ray that misses the box is not cast, and the others stop just
  // past where they leave it (the tolerance keeps a surface on the box's face).
  auto exitOf = [&](std::uint32_t k) {
    const auto inside = clipToBox(eye, sampling.directions[k], std::numeric_limits<double>::infinity(), box);
    return inside ? inside->second : -1.0;
  };
  std::vector<float> lengths;
  lengths.reserve(in_view.size());
  std::size_t kept = 0;
  for (const std::uint32_t k : in_view) {
    const double exit = exitOf(k);
    if (exit < 0) continue;
    in_view[kept++] = k;
    lengths.push_back(static_cast<float>(exit + 1e-4 * (1.0 + exit)));
  }
  in_view.resize(kept);
  std::vector<const EntityId*> hits;
  std::vector<float> distances;
  rays_.castBatch(eye, sampling.directions, in_view, viewer, from.ignored_parts, hits, &distances, &lengths);
  std::vector<std::uint32_t> blocked;
  std::vector<const EntityId*> blockers;
  std::vector<float> blocked_at;
  for (std::size_t i = 0; i < in_view.size(); ++i) {
    if (!hits[i]) continue;
    if (*hits[i] == target) {
      entry.set(in_view[i], KeptView::kSeen, sampling.weights[in_view[i]]);
      continue;
    }
    blocked.push_back(in_view[i]);
    blockers.push_back(hits[i]);
    blocked_at.push_back(distances[i]);
  }
  std::vector<char> alone;
  rays_.hitsAloneBatch(target, eye, sampling.directions, blocked, alone);
  for (std::size_t i = 0; i < blocked.size(); ++i) {
    if (!alone[i]) continue;
    const bool contact = supportAtContact(target, box, eye, sampling.directions[blocked[i]], blocked_at[i]);
    entry.set(blocked[i], contact ? KeptView::kSeen : entry.hiddenBy(*blockers[i]), sampling.weights[blocked[i]]);
  }
  std::erase_if(out_of_view, [&](std::uint32_t k) { return exitOf(k) < 0; });
  rays_.hitsAloneBatch(target, eye, sampling.directions, out_of_view, alone);
  for (std::size_t i = 0; i < out_of_view.size(); ++i) {
    if (!alone[i]) continue;
    entry.set(out_of_view[i], KeptView::kOutside, sampling.weights[out_of_view[i]]);
  }
}

Geometry::Tally Geometry::tallyOf(const KeptView& entry, bool& uniform) {
  Tally tally;
  std::size_t occluders = 0;
  for (std::size_t k = 0; k < entry.count_by.size(); ++k) {
    if (entry.count_by[k] == 0) continue;
    const double w = entry.weight_by[k];
    tally.samples += entry.count_by[k];
    tally.total += w;
    if (k + KeptView::kOutside == KeptView::kOutside) continue;
    tally.in_field += w;
    if (k + KeptView::kOutside == KeptView::kSeen) {
      tally.visible = w;
    } else {
      tally.hidden_by[entry.occluders[k + KeptView::kOutside - KeptView::kSeen - 1]] += w;
      ++occluders;
    }
  }
  const bool seen = entry.count_by.size() > 1 && entry.count_by[KeptView::kSeen - KeptView::kOutside] > 0;
  const bool outside = !entry.count_by.empty() && entry.count_by[0] > 0;
  const int kinds = seen + (occluders > 0) + outside;
  uniform = kinds == 1 && occluders <= 1;
  return tally;
}

bool Geometry::refresh(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                       const sdk::Aabb& box, KeptView& entry) const {
  // Past a few hundred movers a fresh evaluation (a few hundred rays) costs less than testing
  // each mover against the kept rays.
  constexpr std::size_t kMostMovers = 256;
  const auto movers = rays_.changedSince(entry.epoch, kMostMovers);
  if (!movers || movers->count(viewer) || movers->count(target)) return false;
  entry.epoch = rays_.epoch();
  if (movers->empty()) return true;
  // Only the rays a mover blocked before, or whose way to the target it now crosses, can
  // have changed: they alone are cast again.
  const Vec3 eye = from.pose.translation();
  std::vector<const sdk::Aabb*> boxes;  // movers now somewhere between the eye and the target
  for (const auto& id : *movers)
    if (scene_.contains(id) && mayCross(eye, box, scene_.entity(id).world_box)) boxes.push_back(&scene_.entity(id).world_box);
  std::vector<std::uint16_t> moved;  // codes of the samples movers hid
  for (std::size_t k = 0; k < entry.occluders.size(); ++k)
    if (movers->count(entry.occluders[k])) moved.push_back(static_cast<std::uint16_t>(KeptView::kSeen + k + 1));
  const bool blocked_by_mover = std::any_of(moved.begin(), moved.end(), [&](std::uint16_t code) {
    return entry.count_by[code - KeptView::kOutside] > 0;
  });
  if (boxes.empty() && !blocked_by_mover) return true;
  const int n = entry.samples_per_axis;
  const Window window = windowOf(eye, box, n, entry.full_axis);
  Sampling sphere;  // only when too close for a window
  if (!window.valid) sphere = samplingDirections(eye, box, n);
  std::vector<std::array<int, 4>> cells;  // per mover box, the window cells it may cover
  bool any_cell = !window.valid;
  for (const auto* b : boxes) {
    const auto c = window.cellsCovering(eye, *b);
    any_cell = any_cell || !c;
    cells.push_back(c.value_or(std::array<int, 4>{0, n, 0, n}));
  }
  std::vector<Vec3> again;
  std::vector<std::uint32_t> slots;
  std::vector<double> weights;
  for (std::uint32_t k = 0; k < entry.cells.size(); ++k) {
    const std::uint16_t code = entry.cells[k];
    if (code < KeptView::kSeen) continue;
    const int ci = static_cast<int>(k) / n, cj = static_cast<int>(k) % n;
    bool recast = code != KeptView::kSeen && std::find(moved.begin(), moved.end(), code) != moved.end();
    auto covers = [&](const std::array<int, 4>& c) { return ci >= c[0] && ci <= c[1] && cj >= c[2] && cj <= c[3]; };
    const bool maybe = any_cell || std::any_of(cells.begin(), cells.end(), covers);
    if (!recast && !maybe) continue;
    double weight = 1.0;  // the whole sphere's samples weigh the same
    const Vec3 d = window.valid ? window.direction(ci, cj, weight) : sphere.directions[k];
    if (!recast) {
      // Up to where the ray leaves the target's box: the target is met before that.
      const auto inside = clipToBox(eye, d, std::numeric_limits<double>::infinity(), box);
      const double length = inside ? inside->second : -1.0;
      for (std::size_t b = 0; b < boxes.size() && length >= 0 && !recast; ++b) {
        if (covers(cells[b]) && clipToBox(eye, d, length, *boxes[b])) recast = true;
      }
    }
    if (recast) {
      again.push_back(d);
      slots.push_back(k);
      weights.push_back(weight);
    }
  }
  if (again.empty()) return true;
  std::vector<std::uint32_t> all(again.size());
  for (std::uint32_t k = 0; k < all.size(); ++k) all[k] = k;
  // Each up to just past where it leaves the target's box, as when traced.
  std::vector<float> lengths(again.size(), std::numeric_limits<float>::infinity());
  for (std::size_t j = 0; j < again.size(); ++j)
    if (const auto inside = clipToBox(eye, again[j], std::numeric_limits<double>::infinity(), box))
      lengths[j] = static_cast<float>(inside->second + 1e-4 * (1.0 + inside->second));
  std::vector<const EntityId*> hits;
  std::vector<float> distances;
  rays_.castBatch(eye, again, all, viewer, from.ignored_parts, hits, &distances, &lengths);
  for (std::size_t j = 0; j < again.size(); ++j)
    entry.set(slots[j],
              !hits[j] || *hits[j] == target || supportAtContact(target, box, eye, again[j], distances[j])
                  ? KeptView::kSeen
                  : entry.hiddenBy(*hits[j]),
              weights[j]);
  return true;
}

bool Geometry::coarseSuffices(const Tally& tally, bool uniform, double threshold) const {
  if (uniform && tally.samples >= 8) return true;
  // Its samples disagree, but the full grid moves the visible share by a few hundredths
  // (it resolves the coarse grid's boundary cells only): far from the threshold the
  // decision stands, and the full grid is traced only near it, or to look for what hides a
  // target the coarse pass saw hidden by nothing.
  const double share = tally.total > 0 ? tally.visible / tally.total : 0.0;
  return tally.samples >= kDecidedSamples && std::abs(share - threshold) > refine_within_ &&
         (share > threshold || !tally.hidden_by.empty());
}

std::optional<KeptView> Geometry::coarseOf(const Vec3& eye, const sdk::Aabb& box, const KeptView& entry) const {
  const int coarse = std::max(4, samples_per_axis_ / 2);
  if (2 * coarse != entry.samples_per_axis) return std::nullopt;
  const Window window = windowOf(eye, box, coarse, entry.samples_per_axis);
  if (!window.valid) return std::nullopt;
  // The coarse grid is nested in the full one: its sample k is the full grid's fineIndex(k),
  // the same direction, the same weight.
  KeptView out;
  out.reset(static_cast<std::size_t>(coarse * coarse));
  for (std::uint32_t k = 0; k < static_cast<std::uint32_t>(coarse * coarse); ++k) {
    const std::uint16_t code = entry.cells[window.fineIndex(k)];
    if (code == KeptView::kMissed) continue;
    double weight = 0;
    (void)window.direction(static_cast<int>(k) / coarse, static_cast<int>(k) % coarse, weight);
    out.set(k, code <= KeptView::kSeen ? code : out.hiddenBy(entry.occluders[code - KeptView::kSeen - 1]), weight);
  }
  return out;
}

void Geometry::turn(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target, const sdk::Aabb& box,
                    KeptView& entry) const {
  // Samples of the target leave or enter the field. One leaving keeps what it met, now
  // outside the field; one entering was met by the target alone (outside the field, only
  // that was cast), and its scene ray is cast now, as a trace would have.
  const Vec3 eye = from.pose.translation();
  const Eigen::Matrix3d to_view = from.pose.linear().transpose();
  const FieldTest field(from.field);
  const int n = entry.samples_per_axis;
  const Window window = windowOf(eye, box, n, entry.full_axis);
  Sampling sphere;  // only when too close for a window
  if (!window.valid) sphere = samplingDirections(eye, box, n);
  std::vector<Vec3> entering;
  std::vector<std::uint32_t> slots;
  std::vector<double> weights;
  std::vector<float> lengths;
  for (std::uint32_t k = 0; k < entry.cells.size(); ++k) {
    const std::uint16_t code = entry.cells[k];
    if (code == KeptView::kMissed) continue;
    double weight = 1.0;  // the whole sphere's samples weigh the same
    const Vec3 d = window.valid ? window.direction(static_cast<int>(k) / n, static_cast<int>(k) % n, weight)
                                : sphere.directions[k];
    const bool in = field.contains(to_view * d);
    if (code != KeptView::kOutside) {
      if (!in) entry.set(k, KeptView::kOutside, weight);
      continue;
    }
    if (!in) continue;
    const auto inside = clipToBox(eye, d, std::numeric_limits<double>::infinity(), box);
    entering.push_back(d);
    slots.push_back(k);
    weights.push_back(weight);
    lengths.push_back(inside ? static_cast<float>(inside->second + 1e-4 * (1.0 + inside->second))
                             : std::numeric_limits<float>::infinity());
  }
  if (entering.empty()) return;
  std::vector<std::uint32_t> all(entering.size());
  for (std::uint32_t k = 0; k < all.size(); ++k) all[k] = k;
  std::vector<const EntityId*> hits;
  std::vector<float> distances;
  rays_.castBatch(eye, entering, all, viewer, from.ignored_parts, hits, &distances, &lengths);
  for (std::size_t j = 0; j < entering.size(); ++j) {
    const std::uint16_t code = !hits[j]                 ? KeptView::kMissed
                               : *hits[j] == target ||
                                       supportAtContact(target, box, eye, entering[j], distances[j])
                                   ? KeptView::kSeen
                                   : entry.hiddenBy(*hits[j]);
    entry.set(slots[j], code, weights[j]);
  }
}

sdk::Visibility Geometry::naiveVisibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                                          const sdk::Aabb& box, double threshold) const {
  const Vec3 eye = from.pose.translation();
  const Eigen::Matrix3d to_view = from.pose.linear().transpose();
  Tally tally;
  {
    // The baseline: every sample, two rays each (the target alone, then the scene), one at a time.
    const Sampling sampling = samplingDirections(eye, box, samples_per_axis_);
    const FieldTest field(from.field);
    for (std::size_t k = 0; k < sampling.directions.size(); ++k) {
      const Vec3& d = sampling.directions[k];
      if (!rays_.hitsAlone(target, eye, d)) continue;  // not part of P(O)
      ++tally.samples;
      tally.total += sampling.weights[k];
      if (!field.contains(to_view * d)) continue;
      tally.in_field += sampling.weights[k];
      const auto hit = rays_.cast(eye, d, viewer, from.ignored_parts);
      if (!hit || *hit->entity == target || supportAtContact(target, box, eye, d, hit->distance))
        tally.visible += sampling.weights[k];
      else tally.hidden_by[*hit->entity] += sampling.weights[k];
    }
    return tally.result(threshold);
  }
}

sdk::Visibility Geometry::visibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                                     double threshold, const QueryMode& mode) const {
  const sdk::Aabb box = scene_.box(target);  // records the target's pose and shape
  if (grid_width_ > 0) return pixelGridVisibility(viewer, from, target, box, threshold);
  if (mode.naive) return naiveVisibility(viewer, from, target, box, threshold);
  const Vec3 eye = from.pose.translation();
  Tally tally;

  // Wholly outside the field: nothing of it is in view, and no ray needs casting.
  if (outsideField(box, from.pose, from.field)) return tally.result(threshold);

  // The samples of this view of the target, kept from its last evaluation: while neither the
  // viewer nor the target changed, only the rays that something else's motion may have
  // changed are cast again.
  std::string ignored;
  for (const auto& part : from.ignored_parts) ignored += part + "\n";
  // The view is this query's own until it returns: leased from the kept views, or scratch.
  KeptView scratch;
  std::optional<KeptViews::Lease> lease;
  if (!mode.from_scratch)
    lease.emplace(views_.lease({viewer, target, static_cast<int>(from.field.shape),
                                                         from.field.horizontal_deg, from.field.vertical_deg, ignored}));
  KeptView& entry = lease ? **lease : scratch;
  bool uniform = false;
  if (entry.epoch != 0 && entry.full_axis == samples_per_axis_ &&
      (entry.view.translation() - from.pose.translation()).squaredNorm() <= kSameEye * kSameEye &&
      refresh(viewer, from, target, box, entry)) {
    // The same eye, perhaps turned: its rays are the same, only the field moved over them.
    if (entry.view.linear() != from.pose.linear()) {
      turn(viewer, from, target, box, entry);
      entry.view = from.pose;
    }
    tally = tallyOf(entry, uniform);
    if (entry.samples_per_axis == samples_per_axis_) {
      // Kept at the full grid: its coarse samples answer first, as a trace from scratch would
      // (its coarse pass may suffice now that the field or the occluders moved).
      bool coarse_uniform = false;
      if (const auto coarse = coarseOf(eye, box, entry)) {
        const Tally coarse_tally = tallyOf(*coarse, coarse_uniform);
        if (coarseSuffices(coarse_tally, coarse_uniform, threshold)) return coarse_tally.result(threshold);
      }
      return tally.result(threshold);
    }
    if (coarseSuffices(tally, uniform, threshold)) return tally.result(threshold);
  }
  entry.epoch = rays_.epoch();
  entry.view = from.pose;
  entry.full_axis = samples_per_axis_;

  // A coarse pass first; when all its samples agree (all seen, all hidden by one same
  // entity, or all out of the field) its shares stand, as a finer grid could only find
  // details smaller than a coarse cell. Otherwise the full grid is traced.
  const int coarse = std::max(4, samples_per_axis_ / 2);
  Known known;
  if (coarse < samples_per_axis_) {
    entry.samples_per_axis = coarse;
    const Window window = windowOf(eye, box, coarse, samples_per_axis_);
    traceSamples(viewer, from, target, box, samplingDirections(eye, box, coarse, samples_per_axis_), entry);
    tally = tallyOf(entry, uniform);
    if (coarseSuffices(tally, uniform, threshold)) return tally.result(threshold);
    if (window.valid && 2 * coarse == samples_per_axis_) {
      // The coarse samples are samples of the full grid too: what they met stands.
      known.result.assign(static_cast<std::size_t>(samples_per_axis_ * samples_per_axis_), Known::kUnknown);
      for (std::uint32_t k = 0; k < static_cast<std::uint32_t>(coarse * coarse); ++k) {
        const std::uint16_t code = entry.cells[k];
        known.result[window.fineIndex(k)] = code == KeptView::kMissed    ? Known::kNotTarget
                                            : code == KeptView::kOutside ? Known::kOutside
                                                                         : code - KeptView::kSeen;
      }
      known.occluders = entry.occluders;
    }
  }
  entry.samples_per_axis = samples_per_axis_;
  traceSamples(viewer, from, target, box, samplingDirections(eye, box, samples_per_axis_), entry,
               known.result.empty() ? nullptr : &known);
  tally = tallyOf(entry, uniform);
  return tally.result(threshold);
}

}  // namespace vantage::core
