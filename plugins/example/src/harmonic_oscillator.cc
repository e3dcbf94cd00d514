#include "harmonic_oscillator.h"

#include "pliant/core/node.h"
#include "pliant/core/registry.h"

namespace pliant::example {

void HarmonicOscillator::Init() {
  const std::size_t n = restPositions.value().size();
  if (!positions.is_set()) positions.set(restPositions.value());
  if (!velocities.is_set()) velocities.set(std::vector<Vec3>(n, Vec3::Zero()));
  PLIANT_CHECK_INPUT(positions.value().size() == n, positions.location(), Describe(),
                     ": positions has ", positions.value().size(), " points but restPositions ",
                     n);
  PLIANT_CHECK_INPUT(velocities.value().size() == n, velocities.location(), Describe(),
                     ": velocities has ", velocities.value().size(),
                     " points but restPositions ", n);
  UpdateEnergy();
}

void HarmonicOscillator::Solve(const core::StepContext& context) {
  // Implicit midpoint for u = x - x_rest, v:  with a = -(k u + c v)/m + g,
  //   u1 = u0 + h/2 (v0 + v1),  v1 = v0 + h a((u0 + u1)/2, (v0 + v1)/2).
  // Eliminating u1 gives (1 + h c/(2m) + h^2 k/(4m)) v1 = (1 - h c/(2m) - h^2 k/(4m)) v0
  //                                                      - h k/m u0 + h g.
  const double h = context.dt, m = mass.value(), k = stiffness.value(), c = damping.value();
  const Vec3 g = useGravity.value() ? node()->context_gravity() : Vec3::Zero();
  const double a = h * c / (2 * m), b = h * h * k / (4 * m);
  const auto& rest = restPositions.value();
  auto& x = positions.edit();
  auto& v = velocities.edit();
  for (std::size_t i = 0; i < rest.size(); ++i) {
    const Vec3 u0 = x[i] - rest[i];
    const Vec3 v1 = ((1 - a - b) * v[i] - h * k / m * u0 + h * g) / (1 + a + b);
    x[i] = rest[i] + u0 + 0.5 * h * (v[i] + v1);
    v[i] = v1;
  }
  UpdateEnergy();
}

void HarmonicOscillator::UpdateEnergy() {
  double e = 0.0;
  const auto& rest = restPositions.value();
  const auto& x = positions.value();
  const auto& v = velocities.value();
  for (std::size_t i = 0; i < rest.size(); ++i) {
    e += 0.5 * mass.value() * v[i].squaredNorm() +
         0.5 * stiffness.value() * (x[i] - rest[i]).squaredNorm();
  }
  energy.set(e);
}

PLIANT_REGISTER_COMPONENT(HarmonicOscillator, "Solver",
                          "Damped mass-spring points integrated by the implicit midpoint rule");

}  // namespace pliant::example
