// FieldMonitor: writes the numbers of chosen fields to a CSV file at the end of each step of
// the loop ticking it (like SOFA's Monitor, for any numeric field of any component).
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "pliant/core/component.h"

namespace pliant::core {

class FieldMonitor final : public Component {
 public:
  PLIANT_FIELD(std::vector<std::string>, fields, {}, "",
               "Field paths to record, relative to this node ('../osc.positions') or absolute",
               .required = true);
  PLIANT_FIELD(std::string, file, "", "", "CSV file written: time, then one column per number",
               .required = true);
  PLIANT_FIELD(int, every, 1, "steps", "Record every N-th step of the loop ticking this node",
               .min = 1.0);
  PLIANT_FIELD(int, rows, 0, "", "Output: rows written so far", .kind = FieldKind::kOutput);

  void Init() override;
  void Reset() override;
  void OnEndStep(const StepContext& context) override;
  void Cleanup() override;

 private:
  void Open();
  std::vector<BaseField*> sources_;
  std::vector<std::size_t> widths_;
  std::ofstream out_;
};

}  // namespace pliant::core
