#include "engine/explore/results.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"
#include "engine/core/text.h"

namespace cairn::explore {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string ParametersText(const json& task) {
  std::string text;
  for (auto it = task["parameters"].begin(); it != task["parameters"].end(); ++it)
    text += (text.empty() ? "" : " ") + it.key() + "=" + it.value().get<std::string>();
  return text;
}

std::string StructureText(const json& task) {
  return task["structure"]["kind"].get<std::string>() + " " +
         std::to_string(task["structure"]["stones"].get<int>());
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

std::string Html(const std::string& text) {
  std::string escaped;
  for (char c : text) {
    switch (c) {
      case '&':
        escaped += "&amp;";
        break;
      case '<':
        escaped += "&lt;";
        break;
      case '>':
        escaped += "&gt;";
        break;
      case '"':
        escaped += "&quot;";
        break;
      case '\'':
        escaped += "&#39;";
        break;
      default:
        escaped += c;
    }
  }
  return escaped;
}

std::string TwinText(const TaskOutcome& o) {
  return o.twin_runs > 0 ? std::to_string(o.twin_complete) + "/" + std::to_string(o.twin_runs) : "";
}

// A table cell whose sort key is `key` (a number sorts as one).
std::string Cell(const std::string& shown, const std::string& key) {
  return "<td data-v=\"" + Html(key) + "\">" + shown + "</td>";
}

}  // namespace

int SweepResults::StandingCount() const {
  return static_cast<int>(std::count_if(ranked.begin(), ranked.end(),
                                        [](const TaskOutcome& o) { return o.Standing(); }));
}

SweepResults CollectResults(const std::vector<ExploreTask>& tasks, const fs::path& out) {
  SweepResults results;
  results.total = static_cast<int>(tasks.size());
  for (const ExploreTask& task : tasks) {
    const fs::path file = TaskFolder(out, task) / "result.json";
    std::error_code error;
    if (!fs::is_regular_file(file, error)) {
      results.missing.push_back(task.id);
      continue;
    }
    try {
      TaskOutcome outcome =
          OutcomeFromJson(ParseJson(ReadFile(file), file.string()), file.string());
      if (outcome.task != task.ToJson()) {
        results.unreadable.push_back(task.id + ": " + file.string() +
                                     " was made by another sweep's task");
        results.missing.push_back(task.id);
        continue;
      }
      results.ranked.push_back(std::move(outcome));
    } catch (const InputError& problem) {
      results.unreadable.push_back(task.id + ": " + problem.what());
      results.missing.push_back(task.id);
    }
  }
  std::sort(results.ranked.begin(), results.ranked.end(),
            [](const TaskOutcome& a, const TaskOutcome& b) { return a.RanksBefore(b); });
  return results;
}

json ResultsToJson(const SweepSpec& spec, const SweepResults& results) {
  json ranked = json::array();
  int rank = 0;
  for (const TaskOutcome& outcome : results.ranked) {
    json entry = OutcomeToJson(outcome);
    entry.erase("schema");
    entry["rank"] = ++rank;
    ranked.push_back(entry);
  }
  return json{{"schema", kSweepResultsSchema},
              {"spec", spec.document},
              {"tasks", results.total},
              {"done", static_cast<int>(results.ranked.size())},
              {"standing_complete", results.StandingCount()},
              {"missing", results.missing},
              {"unreadable", results.unreadable},
              {"results", ranked}};
}

std::string ResultsCsv(const SweepResults& results) {
  std::ostringstream csv;
  csv << "rank,id,structure,pool,preset,parameters,seed,outcome,placed,requested,complete,"
         "stands,bullet,mujoco,equilibrium,load_factor,height_m,total_cost,twin_runs,"
         "twin_complete,plan_s,twin_s,render_s,error\n";
  int rank = 0;
  for (const TaskOutcome& o : results.ranked) {
    csv << ++rank << "," << o.id << "," << CsvField(StructureText(o.task)) << ","
        << CsvField(o.task["pool"].get<std::string>()) << ","
        << CsvField(o.task["preset"].get<std::string>()) << "," << CsvField(ParametersText(o.task))
        << "," << o.task["seed"].get<unsigned long long>() << "," << CsvField(o.outcome) << ","
        << o.placed << "," << o.requested << "," << o.complete << "," << o.stands << ","
        << o.bullet_stands << "," << o.mujoco_stands << "," << o.equilibrium_holds << ","
        << Fixed(o.load_factor, 4) << "," << Fixed(o.height, 4) << "," << Fixed(o.total_cost, 4)
        << "," << o.twin_runs << "," << o.twin_complete << "," << Fixed(o.timings.plan_s, 2) << ","
        << Fixed(o.timings.twin_s, 2) << "," << Fixed(o.timings.render_s, 2) << ","
        << CsvField(o.error) << "\n";
  }
  return csv.str();
}

std::string GalleryHtml(const SweepSpec& spec, const SweepResults& results,
                        const std::string& sheet, const std::string& title) {
  std::ostringstream page;
  page
      << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>Cairn: "
      << Html(title)
      << "</title>\n<style>\n"
         "body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;margin:24px;color:#222}\n"
         "table{border-collapse:collapse}th,td{padding:4px 8px;border-bottom:1px solid "
         "#ddd;text-align:left;vertical-align:middle}\n"
         "th{cursor:pointer;background:#f2f2f2;position:sticky;top:0}th:hover{background:#e4e4e4}\n"
         "td img{width:160px;display:block}.good{color:#1a7f37}.bad{color:#c62828}\n"
         ".sheet{max-width:100%;margin:12px 0}\n"
         "</style></head><body>\n";
  page << "<h1>" << Html(title) << "</h1>\n<p>" << results.ranked.size() << " of " << results.total
       << " tasks done, " << results.StandingCount()
       << " complete and standing by every judge; library " << Html(spec.library.string())
       << ". Click a column to sort.</p>\n";
  if (!results.missing.empty()) {
    page << "<p class=\"bad\" id=\"missing\">Not done yet (" << results.missing.size() << "): ";
    for (size_t i = 0; i < results.missing.size(); ++i)
      page << (i > 0 ? ", " : "") << Html(results.missing[i]);
    page << "</p>\n";
  }
  if (!sheet.empty())
    page << "<img class=\"sheet\" src=\"" << Html(sheet) << "\" alt=\"contact sheet\">\n";
  page << "<table id=\"results\"><thead><tr>";
  for (const char* column : {"rank", "task", "tower", "structure", "pool", "preset", "parameters",
                             "seed", "placed", "stands", "bullet", "mujoco", "equilibrium",
                             "tilt margin g", "height cm", "cost", "twin", "plan s", "outcome"})
    page << "<th>" << column << "</th>";
  page << "</tr></thead>\n<tbody>\n";
  int rank = 0;
  for (const TaskOutcome& o : results.ranked) {
    ++rank;
    const auto yes = [](bool value) {
      return std::string(value ? "<span class=\"good\">yes</span>"
                               : "<span class=\"bad\">no</span>");
    };
    const std::string thumb =
        o.thumbnail.empty() ? Html(o.thumbnail_problem.empty() ? "no picture" : o.thumbnail_problem)
                            : "<img src=\"tasks/" + Html(o.id) + "/" + Html(o.thumbnail) +
                                  "\" alt=\"task " + Html(o.id) + "\">";
    page << "<tr>" << Cell(std::to_string(rank), std::to_string(rank)) << Cell(Html(o.id), o.id)
         << "<td>" << thumb << "</td>" << Cell(Html(StructureText(o.task)), StructureText(o.task))
         << Cell(Html(o.task["pool"].get<std::string>()), o.task["pool"].get<std::string>())
         << Cell(Html(o.task["preset"].get<std::string>()), o.task["preset"].get<std::string>())
         << Cell(Html(ParametersText(o.task)), ParametersText(o.task))
         << Cell(std::to_string(o.task["seed"].get<unsigned long long>()),
                 std::to_string(o.task["seed"].get<unsigned long long>()))
         << Cell(std::to_string(o.placed) + "/" + std::to_string(o.requested),
                 std::to_string(o.placed))
         << Cell(yes(o.Standing()), o.Standing() ? "1" : "0")
         << Cell(yes(o.bullet_stands), o.bullet_stands ? "1" : "0")
         << Cell(yes(o.mujoco_stands), o.mujoco_stands ? "1" : "0")
         << Cell(yes(o.equilibrium_holds), o.equilibrium_holds ? "1" : "0")
         << Cell(Fixed(o.load_factor, 3), Fixed(o.load_factor, 6))
         << Cell(Fixed(o.height * 100.0, 1), Fixed(o.height, 6))
         << Cell(Fixed(o.total_cost, 3), Fixed(o.total_cost, 6))
         << Cell(TwinText(o),
                 o.twin_runs > 0 ? Fixed(1.0 * o.twin_complete / o.twin_runs, 4) : "-1")
         << Cell(Fixed(o.timings.plan_s, 1), Fixed(o.timings.plan_s, 3))
         << Cell(Html(o.failed ? "error: " + o.error : o.outcome), o.failed ? o.error : o.outcome)
         << "</tr>\n";
  }
  page << "</tbody></table>\n"
          "<script>\n"
          "document.querySelectorAll('#results th').forEach(function(th, column) {\n"
          "  th.addEventListener('click', function() {\n"
          "    var body = document.querySelector('#results tbody');\n"
          "    var down = th.dataset.down !== '1';\n"
          "    th.dataset.down = down ? '1' : '0';\n"
          "    var rows = Array.prototype.slice.call(body.rows);\n"
          "    rows.sort(function(a, b) {\n"
          "      var x = a.cells[column].dataset.v || '', y = b.cells[column].dataset.v || '';\n"
          "      var nx = parseFloat(x), ny = parseFloat(y);\n"
          "      var order = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : x.localeCompare(y);\n"
          "      return down ? order : -order;\n"
          "    });\n"
          "    rows.forEach(function(row) { body.appendChild(row); });\n"
          "  });\n"
          "});\n"
          "</script>\n</body></html>\n";
  return page.str();
}

}  // namespace cairn::explore
