#include "pliant/core/field_monitor.h"

#include <iomanip>

#include "pliant/core/node.h"
#include "pliant/core/registry.h"
#include "pliant/core/scene.h"

namespace pliant::core {

void FieldMonitor::Init() {
  sources_.clear();
  for (const std::string& path : fields.value()) {
    const std::size_t dot = path.rfind('.');
    const std::size_t slash = path.rfind('/');
    PLIANT_CHECK_INPUT(dot != std::string::npos && (slash == std::string::npos || dot > slash),
                       fields.location(), Describe(), ": '", path,
                       "' is not a field path (expected 'component.field')");
    std::string error;
    Base* object = ResolvePath(*node(), path.substr(0, dot), &error);
    PLIANT_CHECK_INPUT(object != nullptr, fields.location(), Describe(), ": '", path, "': ", error);
    BaseField* f = object->FindField(path.substr(dot + 1));
    PLIANT_CHECK_INPUT(f != nullptr, fields.location(), Describe(), ": ", object->Describe(),
                       " has no field '", path.substr(dot + 1), "'");
    sources_.push_back(f);
  }
  Open();
}

void FieldMonitor::Open() {
  out_.close();
  out_.open(file.value());
  PLIANT_CHECK_INPUT(out_.good(), file.location(), Describe(), ": cannot write '", file.value(),
                     "'");
  out_ << std::setprecision(17) << "time";
  widths_.clear();
  for (std::size_t i = 0; i < sources_.size(); ++i) {
    std::size_t n = 0;
    sources_[i]->VisitNumbers([&](double) { ++n; });
    widths_.push_back(n);
    const std::string& path = fields.value()[i];
    for (std::size_t k = 0; k < n; ++k) out_ << ',' << path << (n > 1 ? "[" + std::to_string(k) + "]" : "");
  }
  out_ << '\n';
  rows.set(0);
}

void FieldMonitor::Reset() { Open(); }

void FieldMonitor::OnEndStep(const StepContext& context) {
  if (context.step % every.value() != 0) return;
  out_ << node()->time();  // end of the step, exact (set by the loop)
  for (std::size_t i = 0; i < sources_.size(); ++i) {
    std::size_t n = 0;
    sources_[i]->VisitNumbers([&](double x) {
      out_ << ',' << x;
      ++n;
    });
    if (n != widths_[i]) {
      SetInvalid(StrCat("field '", fields.value()[i], "' had ", widths_[i], " numbers, now ", n));
    }
  }
  out_ << '\n';
  rows.set(rows.value() + 1);
}

void FieldMonitor::Cleanup() { out_.close(); }

PLIANT_REGISTER_COMPONENT(FieldMonitor, "Monitor",
                          "Records the numbers of any fields to a CSV file at every step");

}  // namespace pliant::core
