// The section of a `recap simulate` folder: summary and impact tables, the paper's Figures
// 8 (snapshots), 9 (time histories), 10 (momentum) and 14 (joints), and the capture player,
// composed from the parts that simulate_section.h lists.
#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "document.h"
#include "recap/common/output.h"
#include "recap/planner/metrics.h"
#include "recap/planner/scenario_io.h"
#include "recap/reports/csv.h"
#include "simulate_section.h"

namespace recap::reports::internal {

namespace fs = std::filesystem;
namespace metric = planner::metric;
using simulate::ImpactTable;
using simulate::Panel;
using simulate::PlayerHtml;
using simulate::PoseReader;
using simulate::SnapshotFigure;
using simulate::SnapshotTimes;
using simulate::SummaryTable;
using simulate::TimeFigure;
using simulate::WriteGif;

namespace {

// The chaser's and the target's motion, the panels Figures 9 and 14 share, lettered from
// `first` on.
std::vector<Panel> MotionPanels(char first) {
  auto title = [first](int i, const char* what) {
    return fmt::format("{}: {}", static_cast<char>(first + i), what);
  };
  return {{title(0, "chaser position"), "[m]", {{"base_x_m", "x_0"}, {"base_y_m", "y_0"}}},
          {title(1, "chaser attitude"), "[deg]", {{"base_attitude_deg", "θ_0"}}},
          {title(2, "target velocity"), "[m/s]",
           {{"target_vx_m_s", "v_x"}, {"target_vy_m_s", "v_y"}}},
          {title(3, "target angular velocity"), "[deg/s]", {{"target_spin_deg_s", "ω_t"}}}};
}

std::vector<Panel> Concat(std::vector<Panel> a, const std::vector<Panel>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

}  // namespace

Section SimulateSection(const fs::path& folder, ReportContext& ctx) {
  const nlohmann::json summary = nlohmann::json::parse(ReadTextFile(folder / "summary.json"));
  const CsvTable ts = ReadCsvFile(folder / "timeseries.csv");
  const CsvTable ev = fs::is_regular_file(folder / "events.csv")
                          ? ReadCsvFile(folder / "events.csv")
                          : CsvTable{};
  std::string name = "simulation";
  if (summary.contains("scenario") && summary["scenario"].contains("scenario")) {
    name = summary["scenario"]["scenario"].value("name", name);
  }
  Section sec;
  sec.id = ctx.prefix + "simulation";
  sec.title = "Simulation " + name;

  const std::string outcome = summary.value("outcome", "?");
  const double t_c = JsonNumber(summary, metric::kCaptureTime);
  const double end = JsonNumber(summary, metric::kEndTime);
  std::string lead = fmt::format("Scenario `{}` ({} rows of timeseries.csv, {} impacts in "
                                 "events.csv): outcome {}",
                                 name, ts.rows.size(), ev.rows.size(), outcome);
  if (std::isfinite(t_c)) lead += fmt::format(" at t_c = {:.3f} s", t_c);
  if (summary.contains("impact_sequence") && summary["impact_sequence"].is_array() &&
      !summary["impact_sequence"].empty()) {
    std::string arms;
    for (const auto& arm : summary["impact_sequence"]) {
      if (!arms.empty()) arms += ',';
      arms += arm.dump();
    }
    lead += "; arms of the successive impacts: " + arms;
  }
  const std::string message = summary.value("message", "");
  if (!message.empty()) lead += " (" + message + ")";
  sec.Paragraph(lead + ".");

  AddTableBlock(sec, ctx, SummaryTable(summary, ctx.prefix + "summary"));

  if (ts.rows.size() < 2) {
    sec.Paragraph("The time series has fewer than two rows: no figure can be drawn.");
    ctx.notes().push_back(folder.string() + ": time series too short for figures");
    return sec;
  }

  // The robot, for the drawings: scenario.toml (summary.json's "scenario" is the same
  // content) through the scenario parser, so the geometry is the one that was simulated.
  std::optional<planner::Scenario> scenario;
  try {
    if (fs::is_regular_file(folder / "scenario.toml")) {
      scenario = planner::ScenarioDocument::FromFile((folder / "scenario.toml").string()).Build();
    }
  } catch (const std::exception& e) {
    ctx.notes().push_back(folder.string() + ": scenario.toml unusable for drawings: " + e.what());
  }
  std::vector<double> onsets;
  for (size_t r = 0; r < ev.rows.size(); ++r) onsets.push_back(ev.Number(r, ev.Column("onset_s")));
  const double t_end = std::isfinite(end) ? end : ts.Number(ts.rows.size() - 1, ts.Column("t_s"));

  if (scenario) {
    const dynamics::Robot& robot = scenario->model.robot;
    const double r_t = scenario->model.target.radius;
    const double r_e = robot.arms[0].tip_radius;
    PoseReader poses(ts, robot);
    if (const std::string missing = poses.Missing(); !missing.empty()) {
      ctx.notes().push_back(folder.string() + ": timeseries.csv lacks " + missing +
                            ": no snapshots or animation");
    } else {
      AddFigureBlock(sec, SnapshotFigure(ctx, poses,
                                         SnapshotTimes(ctx.options().snapshot_times, t_end),
                                         r_t, r_e));
      Block player = Block::Of(Block::Kind::kHtml);
      player.text = "<h3>Animation of the capture</h3>\n" +
                    PlayerHtml(ctx.prefix + "player", poses, ts, robot, r_t, r_e,
                               ctx.options().animation_frames, t_end) +
                    "<p class=\"note\">The capture replayed from timeseries.csv: Play/Pause, "
                    "Next frame or drag the slider. Tips turn dark while in contact.</p>\n";
      player.markdown =
          "The HTML report (report.html) has a player of the capture (play/pause and a time "
          "slider) made from the same time series.";
      if (ctx.options().gif_frames > 0) {
        const std::string gif = WriteGif(ctx, poses, ts, r_t, r_e, ctx.options().gif_frames, t_end);
        player.text += fmt::format(
            "<p class=\"files\">For slides: an animated GIF of the capture ({} frames, plays "
            "anywhere without a network): <a href=\"animation/{}.gif\">GIF</a><a "
            "href=\"animation/{}.gp\">gnuplot script</a><a "
            "href=\"animation/{}.dat\">data</a></p>\n",
            ctx.options().gif_frames, gif, gif, gif);
        player.markdown += fmt::format(" For slides: an animated GIF, `animation/{}.gif`.", gif);
      }
      sec.blocks.push_back(player);
    }
  } else {
    ctx.notes().push_back(folder.string() + ": no scenario.toml: no snapshots or animation");
  }

  AddFigureBlock(sec, TimeFigure(
      ctx, ts, "fig9-time-histories", "Figure 9: time histories",
      "Chaser base position and attitude, the target's linear and angular velocity, and the "
      "total force and torque the tips exert on the target (the paper's Figure 9). Dashed "
      "lines: impact onsets (events.csv).",
      Concat(MotionPanels('A'),
             {{"E: force on the target", "[N]", {{"force_x_N", "F_x"}, {"force_y_N", "F_y"}}},
              {"F: torque on the target", "[N m]", {{"torque_Nm", "τ_t"}}}}),
      3, 2, onsets));

  AddFigureBlock(sec, TimeFigure(
      ctx, ts, "fig10-momentum", "Figure 10: momentum",
      "Linear momentum (x, y) and angular momentum about the inertial origin of the chaser, "
      "the target and the whole system (the paper's Figure 10): the exchange between chaser "
      "and target at each impact, and a constant total.",
      {{"A: linear momentum x", "[N s]",
        {{"chaser_px_Ns", "chaser"}, {"target_px_Ns", "target"}, {"total_px_Ns", "total"}}},
       {"B: linear momentum y", "[N s]",
        {{"chaser_py_Ns", "chaser"}, {"target_py_Ns", "target"}, {"total_py_Ns", "total"}}},
       {"C: angular momentum", "[N m s]",
        {{"chaser_L_Nms", "chaser"}, {"target_L_Nms", "target"}, {"total_L_Nms", "total"}}}},
      3, 1, onsets));

  // The paper's Figure 14 (its test-bed experiment): the joint angles of each arm next to
  // the chaser's and the target's motion.
  std::array<Panel, dynamics::kNumArms> joints;
  for (int k = 0; k < dynamics::kNumArms; ++k) {
    joints[k] = {fmt::format("{}: joint angles, arm {}", k == 0 ? "A" : "B", k + 1), "[deg]", {}};
    for (int j = 1; ts.Has(fmt::format("joint_{}_{}_deg", k + 1, j)); ++j) {
      joints[k].series.push_back(
          {fmt::format("joint_{}_{}_deg", k + 1, j), fmt::format("φ_{{{}{}}}", k + 1, j)});
    }
  }
  if (joints[0].series.empty() && joints[1].series.empty()) {
    ctx.notes().push_back(folder.string() + ": timeseries.csv has no joint_*_deg: no Figure 14");
  } else {
    AddFigureBlock(sec, TimeFigure(
        ctx, ts, "fig14-joints-and-motion", "Figure 14: joint angles and motion",
        "The joint angles of arm 1 and of arm 2, the chaser base's position and attitude, and "
        "the target's linear and angular velocity (the panels of the paper's Figure 14, its "
        "test-bed experiment). Dashed lines: impact onsets (events.csv).",
        Concat({joints[0], joints[1]}, MotionPanels('C')), 3, 2, onsets));
  }

  if (ev.rows.empty()) {
    sec.Paragraph("No impact happened (events.csv is empty).");
  } else {
    AddTableBlock(sec, ctx, ImpactTable(ev, ctx.prefix + "impacts"));
  }
  return sec;
}

}  // namespace recap::reports::internal
