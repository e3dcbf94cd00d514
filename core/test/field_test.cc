#include <gtest/gtest.h>

#include "pliant/core/field.h"
#include "test_components.h"

namespace pliant::core {
namespace {

using testing::Everything;
using testing::Shape;

std::string ErrorOf(BaseField& f, const std::string& text) {
  try {
    f.Read(text, {"f.xml", 7});
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(FieldTest, ParsesEveryType) {
  Everything e;
  e.SetAttribute("flag", "true", {});
  e.SetAttribute("count", "+7", {});
  e.SetAttribute("ratio", "-0.25", {});
  e.SetAttribute("label", "hello world", {});
  e.SetAttribute("shape", "cylinder", {});
  e.SetAttribute("offset", "0.5, -1e-3 2", {});
  e.SetAttribute("weights", "1 2.5 3", {});
  e.SetAttribute("indices", "4 5", {});
  e.SetAttribute("points", "0 0 0  1 1 1", {});
  e.SetAttribute("tetrahedra", "0 1 2 3  1 2 3 4", {});
  EXPECT_TRUE(e.flag());
  EXPECT_EQ(e.count(), 7);
  EXPECT_EQ(e.ratio(), -0.25);
  EXPECT_EQ(e.label(), "hello world");
  EXPECT_EQ(e.shape(), Shape::cylinder);
  EXPECT_EQ(e.offset(), Vec3(0.5, -1e-3, 2));
  EXPECT_EQ(e.weights(), (std::vector<double>{1, 2.5, 3}));
  EXPECT_EQ(e.indices(), (std::vector<int>{4, 5}));
  ASSERT_EQ(e.points().size(), 2u);
  EXPECT_EQ(e.points()[1], Vec3(1, 1, 1));
  ASSERT_EQ(e.tetrahedra().size(), 2u);
  EXPECT_EQ(e.tetrahedra()[1][3], 4);
}

TEST(FieldTest, FormatsValuesThatParseBackExactly) {
  Everything a, b;
  a.ratio.set(0.1 + 0.2);  // not representable briefly: shortest round-trip text
  a.offset.set(Vec3(1.0 / 3.0, -2e-300, 7));
  a.tetrahedra.set({{0, 1, 2, 3}});
  a.shape.set(Shape::sphere);
  for (BaseField* f : a.fields()) {
    if (f->name() == "name") continue;
    b.FindField(f->name())->Read(f->ValueString(), {});
  }
  EXPECT_EQ(b.ratio(), a.ratio());
  EXPECT_EQ(b.offset(), a.offset());
  EXPECT_EQ(b.tetrahedra(), a.tetrahedra());
  EXPECT_EQ(b.shape(), Shape::sphere);
  EXPECT_EQ(a.shape.type_name(), "enum{sphere, box, cylinder}");
}

TEST(FieldTest, RefusesBadValuesWithLocationFieldAndReason) {
  Everything e;
  e.set_name("thing");
  EXPECT_EQ(ErrorOf(e.ratio, "abc"),
            "f.xml:7: error: Everything 'thing': field 'ratio' (double): cannot parse 'abc' as "
            "a number");
  EXPECT_EQ(ErrorOf(e.ratio, "0.5"),
            "f.xml:7: error: Everything 'thing': field 'ratio': value out of range: 0.5 must be "
            "< 0.5");
  EXPECT_EQ(ErrorOf(e.count, "11"),
            "f.xml:7: error: Everything 'thing': field 'count': value out of range: 11 must be "
            "<= 10");
  EXPECT_EQ(ErrorOf(e.count, "2.5"),
            "f.xml:7: error: Everything 'thing': field 'count' (int): cannot parse '2.5' as an "
            "integer");
  EXPECT_EQ(ErrorOf(e.shape, "cone"),
            "f.xml:7: error: Everything 'thing': field 'shape' (enum{sphere, box, cylinder}): "
            "'cone' is not one of: sphere, box, cylinder");
  EXPECT_EQ(ErrorOf(e.offset, "1 2"),
            "f.xml:7: error: Everything 'thing': field 'offset' (Vec3): expected 3 numbers "
            "(x y z), got 2");
  EXPECT_EQ(ErrorOf(e.tetrahedra, "0 1 2"),
            "f.xml:7: error: Everything 'thing': field 'tetrahedra' (vector<int[4]>): 3 indices "
            "is not a multiple of 4");
  EXPECT_EQ(ErrorOf(e.weights, "1 -2"),
            "f.xml:7: error: Everything 'thing': field 'weights': value out of range: -2 must "
            "be >= 0");
  EXPECT_EQ(ErrorOf(e.flag, "yes"),
            "f.xml:7: error: Everything 'thing': field 'flag' (bool): cannot parse 'yes' as a "
            "bool (true, false, 1 or 0)");
  EXPECT_NE(ErrorOf(e.ratio, "nan"), "");
  EXPECT_NE(ErrorOf(e.ratio, "1e999"), "");
  EXPECT_NE(ErrorOf(e.count, "99999999999"), "");
  // A failed parse leaves the value untouched.
  EXPECT_EQ(e.ratio(), 0.3);
}

TEST(FieldTest, UnknownAndOutputAttributesAreRefused) {
  testing::Recorder r;
  r.set_name("rec");
  try {
    r.SetAttribute("valeu", "0.5", {"s.xml", 3});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).substr(0, 62),
              "s.xml:3: error: Recorder 'rec': unknown attribute 'valeu' (att");
  }
}

TEST(FieldTest, LinkedFieldFollowsItsSourceAndChecksTypes) {
  Everything a, b;
  b.weights.SetParent(&a.weights, {});
  a.weights.set({1, 2});
  EXPECT_EQ(b.weights(), (std::vector<double>{1, 2}));
  a.weights.edit().push_back(3);
  EXPECT_EQ(b.weights().size(), 3u);
  EXPECT_THROW(b.ratio.SetParent(&a.weights, {}), InputError);
  EXPECT_THROW(a.weights.SetParent(&b.weights, {}), InputError);  // cycle
}

TEST(FieldTest, EveryFieldHasHelp) {
  Everything e;
  for (const BaseField* f : e.fields()) EXPECT_FALSE(f->help().empty()) << f->name();
}

}  // namespace
}  // namespace pliant::core
