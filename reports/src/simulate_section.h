// The parts of a `recap simulate` folder's section (simulate_section.cc composes them):
//   simulate_section_figures.cc  Figures 8 (snapshots), 9, 10 and 14 (time histories)
//   simulate_section_player.cc   the capture player (inline SVG) and the animated GIF
//   simulate_section_tables.cc   the summary and impact tables
// and what they share: reading the chaser's and the target's pose from a time-series row.
#pragma once

#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "document.h"
#include "recap/reports/csv.h"
#include "recap/common/units.h"

namespace recap::reports::internal::simulate {

using common::kDegToRad;

// The pose of chaser and target in one time-series row, in drawing terms.
struct Pose {
  double t = 0;
  ChaserDrawing chaser;
  Eigen::Vector2d target = Eigen::Vector2d::Zero();
  double target_angle = 0;
  bool contact[2] = {false, false};
};

class PoseReader {
 public:
  PoseReader(const CsvTable& ts, const dynamics::Robot& robot) : ts_(ts), robot_(robot) {
    t_ = ts.Column("t_s");
    base_ = {ts.Column("base_x_m"), ts.Column("base_y_m"), ts.Column("base_attitude_deg")};
    target_ = {ts.Column("target_x_m"), ts.Column("target_y_m"), ts.Column("target_attitude_deg")};
    contact_ = {ts.Column("contact_1"), ts.Column("contact_2")};
    for (int k = 0; k < dynamics::kNumArms; ++k) {
      for (int j = 0; j < robot.NumLinks(k); ++j) {
        joints_.push_back(ts.Column(fmt::format("joint_{}_{}_deg", k + 1, j + 1)));
      }
    }
  }
  // "" when every column the drawing needs is present, else the first missing one.
  std::string Missing() const {
    if (t_ < 0) return "t_s";
    for (int c : base_) if (c < 0) return "base_*";
    for (int c : target_) if (c < 0) return "target_*";
    for (int c : joints_) if (c < 0) return "joint_*_deg";
    return "";
  }
  Pose At(size_t row) const {
    Pose p;
    p.t = ts_.Number(row, t_);
    Eigen::VectorXd q(robot_.Dof());
    q(0) = ts_.Number(row, base_[0]);
    q(1) = ts_.Number(row, base_[1]);
    q(2) = ts_.Number(row, base_[2]) * kDegToRad;
    for (size_t i = 0; i < joints_.size(); ++i) q(3 + i) = ts_.Number(row, joints_[i]) * kDegToRad;
    p.chaser = DrawChaser(robot_, q);
    p.target = {ts_.Number(row, target_[0]), ts_.Number(row, target_[1])};
    p.target_angle = ts_.Number(row, target_[2]) * kDegToRad;
    for (int k = 0; k < 2; ++k)
      p.contact[k] = contact_[k] >= 0 && ts_.Number(row, contact_[k]) > 0.5;
    return p;
  }
  // The last row at or before time t (the first row for t before the start).
  size_t RowAt(double t) const {
    size_t best = 0;
    for (size_t r = 0; r < ts_.rows.size(); ++r) {
      if (ts_.Number(r, t_) <= t + 1e-9) best = r;
      else break;
    }
    return best;
  }

 private:
  const CsvTable& ts_;
  const dynamics::Robot& robot_;
  int t_;
  std::array<int, 3> base_, target_;
  std::array<int, 2> contact_;
  std::vector<int> joints_;
};

// ---- simulate_section_figures.cc ----

// The requested snapshot times, else t = 0, round steps and the end: about six panels.
std::vector<double> SnapshotTimes(const std::vector<double>& requested, double end);
// Figure 8: chaser and target drawn at each of `times`.
Figure SnapshotFigure(ReportContext& ctx, const PoseReader& poses, const std::vector<double>& times,
                      double r_t, double r_e);

// A multi-panel time-history figure: each panel plots some columns against t_s.
struct Series {
  std::string column, label;  // label: gnuplot enhanced text (θ_0, v_x)
};
struct Panel {
  std::string title, ylabel;  // ylabel: a unit in brackets, [deg/s]
  std::vector<Series> series;
};
Figure TimeFigure(ReportContext& ctx, const CsvTable& ts, const std::string& name,
                  const std::string& title, const std::string& caption,
                  const std::vector<Panel>& panels, int rows, int cols,
                  const std::vector<double>& marks);

// ---- simulate_section_player.cc ----

// An animated GIF of the capture for slides (gnuplot's gif terminal): per frame the base,
// the arms, the tips (dark while in contact) and the target with its rotation mark, in a
// fixed frame that holds the whole run. Written to animation/, returns its file name.
std::string WriteGif(ReportContext& ctx, const PoseReader& poses, const CsvTable& ts,
                     double r_t, double r_e, int frames, double end);

// The capture player: an inline SVG whose elements the page's script moves frame by frame.
std::string PlayerHtml(const std::string& id, const PoseReader& poses, const CsvTable& ts,
                       const dynamics::Robot& robot, double r_t, double r_e, int frames,
                       double end);

// ---- simulate_section_tables.cc ----

Table SummaryTable(const nlohmann::json& s, const std::string& name);
Table ImpactTable(const CsvTable& ev, const std::string& name);

}  // namespace recap::reports::internal::simulate
