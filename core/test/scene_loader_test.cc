// The XML loader: what it builds, and the message of every kind of bad input.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pliant/core/scene.h"
#include "test_components.h"

namespace pliant::core {
namespace {

namespace fs = std::filesystem;

class SceneLoaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::RegisterTestComponents();
    dir_ = fs::path(::testing::TempDir()) /
           ("pliant_loader_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  // The message of the error that loading + init raises, with the temp folder cut out.
  std::string ErrorOfString(const std::string& xml) {
    try {
      auto scene = Scene::LoadString(xml, "scene.xml", dir_.string());
      scene->Init();
    } catch (const InputError& e) {
      return Clean(e.what());
    }
    return "(no error)";
  }
  std::string ErrorOfFile(const std::string& name) {
    try {
      auto scene = Scene::LoadFile((dir_ / name).string());
      scene->Init();
    } catch (const InputError& e) {
      return Clean(e.what());
    }
    return "(no error)";
  }
  std::string Clean(std::string s) {
    const std::string d = dir_.string() + "/";
    for (std::size_t p; (p = s.find(d)) != std::string::npos;) s.erase(p, d.size());
    return s;
  }
  fs::path dir_;
};

TEST_F(SceneLoaderTest, BuildsTreeWithContextAndFields) {
  auto scene = Scene::LoadString(R"(
<Node name="root" dt="0.02" gravity="0 -9.8 0">
  <Everything name="e" needed="5" shape="sphere"/>
  <Node name="child" dt="0.5">
    <Node name="grandchild">
      <Recorder name="r" value="0.25"/>
    </Node>
  </Node>
</Node>)");
  scene->Init();
  auto* g = scene->Find<Node>("child/grandchild");
  ASSERT_NE(g, nullptr);
  EXPECT_EQ(g->context_dt(), 0.5);
  EXPECT_EQ(g->context_gravity(), Vec3(0, -9.8, 0));
  EXPECT_EQ(g->path(), "/child/grandchild");
  auto* r = scene->Find<testing::Recorder>("/child/grandchild/r");
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->path(), "/child/grandchild/r");
  EXPECT_EQ(r->location().line, 6);
  EXPECT_EQ(scene->FindField("e.needed")->ValueString(), "5");
  EXPECT_EQ(scene->FindField("dt")->ValueString(), "0.02");
  EXPECT_EQ(scene->FindField("/child/grandchild/r.value")->ValueString(), "0.25");
  scene->SetField("child/grandchild/r.value", "0.5");
  EXPECT_EQ(r->value(), 0.5);
}

TEST_F(SceneLoaderTest, ResolvesLinksOfEveryForm) {
  auto scene = Scene::LoadString(R"(
<Node>
  <Recorder name="top" value="0.7"/>
  <Node name="a">
    <Recorder name="r1"/>
    <Node name="b">
      <Recorder name="r2" input="@/top.value"/>
      <Everything name="e" needed="@../r1.input" state="@../../top" recorders="@../r1 @r2 @./r2"/>
    </Node>
  </Node>
</Node>)");
  scene->Init();
  auto* e = scene->Find<testing::Everything>("a/b/e");
  auto* r2 = scene->Find<testing::Recorder>("a/b/r2");
  EXPECT_EQ(r2->input(), 0.7);
  EXPECT_EQ(dynamic_cast<Component*>(e->state.get()), scene->Find<Component>("top"));
  ASSERT_EQ(e->recorders.size(), 3u);
  EXPECT_EQ(e->recorders[0], scene->Find<testing::Recorder>("a/r1"));
  EXPECT_EQ(e->recorders[2], r2);
  scene->Find<testing::Recorder>("top")->value.set(0.1);
  EXPECT_EQ(r2->input(), 0.1);  // the linked field follows its source
}

TEST_F(SceneLoaderTest, UnknownComponentSuggestsClosestNames) {
  EXPECT_EQ(ErrorOfString("<Node>\n  <Recordr/>\n</Node>"),
            "scene.xml:2: error: unknown component <Recordr> in node '/'; did you mean "
            "'Recorder'? (is a <RequiredPlugin> missing?)");
}

TEST_F(SceneLoaderTest, UnknownAttributeIsAnError) {
  EXPECT_EQ(ErrorOfString("<Node>\n<FailAt name='f' stepp='3'/>\n</Node>"),
            "scene.xml:2: error: FailAt '/f': unknown attribute 'stepp' (attributes: name, "
            "step)");
  EXPECT_EQ(ErrorOfString("<Node dtt='1'/>"),
            "scene.xml:1: error: Node '/': unknown attribute 'dtt' (attributes: name, dt, "
            "gravity)");
}

TEST_F(SceneLoaderTest, UnparsableAndOutOfRangeValues) {
  EXPECT_EQ(ErrorOfString("<Node>\n\n<Everything name='e' needed='1' count='many'/></Node>"),
            "scene.xml:3: error: Everything '/e': field 'count' (int): cannot parse 'many' as "
            "an integer");
  EXPECT_EQ(ErrorOfString("<Node><Everything name='e' needed='1' ratio='0.7'/></Node>"),
            "scene.xml:1: error: Everything '/e': field 'ratio': value out of range: 0.7 must "
            "be < 0.5");
  EXPECT_EQ(ErrorOfString("<Node dt='-1'/>"),
            "scene.xml:1: error: Node '/': field 'dt': value out of range: -1 must be > 0");
}

TEST_F(SceneLoaderTest, LinkToNothingOrToTheWrongType) {
  EXPECT_EQ(ErrorOfString("<Node>\n<Everything name='e' needed='1' state='@../nothing'/></Node>"),
            "scene.xml:2: error: Everything '/e': link 'state' = '@../nothing' points to "
            "nothing: '..' goes above the root node in '../nothing'");
  EXPECT_EQ(ErrorOfString("<Node><Node name='a'/>\n<Everything name='e' needed='1' "
                          "state='@a/r'/></Node>"),
            "scene.xml:2: error: Everything '/e': link 'state' = '@a/r' points to nothing: no "
            "component or node 'r' in node '/a'");
  EXPECT_EQ(ErrorOfString("<Node><FailAt name='f'/>\n<Everything name='e' needed='1' "
                          "state='@f'/></Node>"),
            "scene.xml:2: error: Everything '/e': link 'state' = '@f' points to FailAt '/f', "
            "which is not a pliant::core::StateContainer");
  EXPECT_EQ(ErrorOfString("<Node><FailAt name='f'/>\n<Everything name='e' needed='@f.step'/>"
                          "</Node>"),
            "scene.xml:2: error: Everything '/e': field 'needed' (double) cannot take its value "
            "from FailAt '/f': field 'step' (int): the types differ");
  EXPECT_EQ(ErrorOfString("<Node><FailAt name='f'/>\n<Everything name='e' needed='@f.stp'/>"
                          "</Node>"),
            "scene.xml:2: error: Everything '/e': field 'needed' = '@f.stp': FailAt '/f' has no "
            "field 'stp'");
}

TEST_F(SceneLoaderTest, MissingRequiredField) {
  EXPECT_EQ(ErrorOfString("<Node>\n<Everything name='e'/></Node>"),
            "scene.xml:2: error: Everything '/e': required field 'needed' is not set (A "
            "required value)");
}

TEST_F(SceneLoaderTest, DuplicateNamesAndMalformedXml) {
  EXPECT_EQ(ErrorOfString("<Node><FailAt name='x'/>\n<Node name='x'/></Node>"),
            "scene.xml:2: error: Node '/': two objects are named 'x' (names must be unique in a "
            "node)");
  EXPECT_EQ(ErrorOfString("<Node>\n<FailAt name='x'>\n</Node>"),
            "scene.xml:2: error: XML syntax error: <FailAt> opened at line 2, column 1 is closed "
            "by </Node> at line 3, column 1 (tinyxml2: Error=XML_ERROR_MISMATCHED_ELEMENT "
            "ErrorID=14 (0xe) Line number=2: XMLElement name=FailAt)");
  EXPECT_EQ(ErrorOfString("<Scene/>"),
            "scene.xml:1: error: the root element is <Scene>, expected <Node>");
  EXPECT_EQ(ErrorOfString(""),
            "scene.xml:1: error: XML syntax error: the file has no element (empty or only blanks "
            "and comments) (tinyxml2: Error=XML_ERROR_EMPTY_DOCUMENT ErrorID=13 (0xd) Line "
            "number=0)");
}

TEST_F(SceneLoaderTest, AnUnclosedElementIsNamedWithTheLineItWasOpenedAt) {
  Write("open.xml", "<Node dt='0.01'>\n  <FailAt name='x'/>\n");
  EXPECT_EQ(ErrorOfFile("open.xml"),
            "open.xml:1: error: XML syntax error: <Node> opened at line 1, column 1 is never "
            "closed: the file ends at line 3 (close it with </Node> or write it <Node .../>) "
            "(tinyxml2: Error=XML_ERROR_PARSING ErrorID=15 (0xf) Line number=1)");
  // Nested: the innermost element left open, then the ones around it.
  EXPECT_EQ(ErrorOfString("<Node>\n  <Node name='a'>\n    <FailAt name='x'/>\n"),
            "scene.xml:2: error: XML syntax error: <Node> opened at line 2, column 3 is never "
            "closed (nor is <Node> opened at line 1, column 1): the file ends at line 4 (close "
            "it with </Node> or write it <Node .../>) (tinyxml2: Error=XML_ERROR_PARSING "
            "ErrorID=15 (0xf) Line number=2)");
  // Comments, quoted '>' and self-closing elements do not count as open tags.
  EXPECT_EQ(ErrorOfString("<Node>\n<!-- <Node> -->\n<FailAt name='a>b'/>\n<Node name='c'>\n"),
            "scene.xml:4: error: XML syntax error: <Node> opened at line 4, column 1 is never "
            "closed (nor is <Node> opened at line 1, column 1): the file ends at line 5 (close "
            "it with </Node> or write it <Node .../>) (tinyxml2: Error=XML_ERROR_PARSING "
            "ErrorID=15 (0xf) Line number=4)");
}

TEST_F(SceneLoaderTest, MalformedXmlSaysWhereAndWhat) {
  EXPECT_EQ(ErrorOfString("<Node>\n  <Node name='a'>\n  </Nod>\n</Node>\n"),
            "scene.xml:2: error: XML syntax error: <Node> opened at line 2, column 3 is closed "
            "by </Nod> at line 3, column 3 (tinyxml2: Error=XML_ERROR_MISMATCHED_ELEMENT "
            "ErrorID=14 (0xe) Line number=2: XMLElement name=Node)");
  EXPECT_EQ(ErrorOfString("<Node>\n  <FailAt name='x/>\n</Node>\n"),
            "scene.xml:2: error: XML syntax error: malformed attribute (write name=\"value\" or "
            "name='value', each name once) (tinyxml2: Error=XML_ERROR_PARSING_ATTRIBUTE "
            "ErrorID=7 (0x7) Line number=2: XMLElement name=FailAt)");
  EXPECT_EQ(ErrorOfString("<Node>\n\n  <FailAt name=x/>\n</Node>\n"),
            "scene.xml:3: error: XML syntax error: malformed attribute (write name=\"value\" or "
            "name='value', each name once) (tinyxml2: Error=XML_ERROR_PARSING_ATTRIBUTE "
            "ErrorID=7 (0x7) Line number=3: XMLElement name=FailAt)");
  EXPECT_EQ(ErrorOfString("<Node>\n<!-- no end\n</Node>\n"),
            "scene.xml:2: error: XML syntax error: unterminated comment (<!-- without -->) "
            "(tinyxml2: Error=XML_ERROR_PARSING_COMMENT ErrorID=10 (0xa) Line number=2)");
  // tinyxml2 takes this file without a word; the loader does not.
  EXPECT_EQ(ErrorOfString("<Node/>\n</Node>\n"),
            "scene.xml:2: error: XML syntax error: </Node> at line 2, column 1 closes no open "
            "element");
  EXPECT_EQ(ErrorOfString("<Node/>\n<Node name='b'/>\n"),
            "scene.xml:2: error: <Node> after the root element <Node> (closed at or before this "
            "line): a scene has one root <Node>; put the rest inside it");
  Write("blank.xml", "  \n\n");
  EXPECT_EQ(ErrorOfFile("blank.xml"),
            "blank.xml:1: error: XML syntax error: the file has no element (empty or only blanks "
            "and comments) (tinyxml2: Error=XML_ERROR_EMPTY_DOCUMENT ErrorID=13 (0xd) Line "
            "number=0)");
}

TEST_F(SceneLoaderTest, ABinaryFileIsNotText) {
  // A PNG header: 0x89 'PNG' CR LF 0x1a LF, then binary data with NUL bytes.
  std::ofstream(dir_ / "picture.xml", std::ios::binary)
      << std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16);
  EXPECT_EQ(ErrorOfFile("picture.xml"),
            "picture.xml:2: error: XML syntax error: control byte 0x1a at line 2, column 1: this "
            "is not a text file (is it the XML file you meant?) (tinyxml2: "
            "Error=XML_ERROR_PARSING_TEXT ErrorID=8 (0x8) Line number=1)");
  EXPECT_EQ(ErrorOfString(std::string("<Node>\0</Node>", 14)).rfind(
                "scene.xml:1: error: XML syntax error: control byte 0x00 at line 1, column 7: "
                "this is not a text file",
                0),
            0u);
}

TEST_F(SceneLoaderTest, IncludeIsRelativeToTheIncludingFile) {
  fs::create_directories(dir_ / "parts");
  Write("main.xml", "<Node>\n  <include href='parts/object.xml' name='left'/>\n"
                    "  <include href='parts/object.xml' name='right'/>\n</Node>");
  Write("parts/object.xml", "<Node name='object'>\n  <include href='leaf.xml'/>\n</Node>");
  Write("parts/leaf.xml", "<Node name='leaf' dt='0.1'><Recorder name='r'/></Node>");
  auto scene = Scene::LoadFile((dir_ / "main.xml").string());
  scene->Init();
  EXPECT_NE(scene->Find<testing::Recorder>("left/leaf/r"), nullptr);
  EXPECT_NE(scene->Find<testing::Recorder>("right/leaf/r"), nullptr);
  EXPECT_EQ(scene->Find<Node>("right/leaf")->context_dt(), 0.1);
  // Locations point into the included file.
  EXPECT_EQ(Clean(scene->Find<Component>("left/leaf/r")->location().ToString()),
            "parts/leaf.xml:1");
}

TEST_F(SceneLoaderTest, IncludeNotFoundAndCycles) {
  Write("main.xml", "<Node>\n\n  <include href='missing.xml'/>\n</Node>");
  EXPECT_EQ(ErrorOfFile("main.xml"),
            "main.xml:3: error: included file 'missing.xml' not found");
  Write("a.xml", "<Node name='a'>\n  <include href='b.xml'/>\n</Node>");
  Write("b.xml", "<Node name='b'>\n\n  <include href='a.xml'/>\n</Node>");
  EXPECT_EQ(ErrorOfFile("a.xml"), "b.xml:3: error: include cycle: a.xml -> b.xml -> a.xml");
  Write("self.xml", "<Node name='s'><include href='self.xml'/></Node>");
  EXPECT_EQ(ErrorOfFile("self.xml"), "self.xml:1: error: include cycle: self.xml -> self.xml");
  EXPECT_EQ(ErrorOfString("<Node>\n<include/></Node>"),
            "scene.xml:2: error: <include> needs an href attribute");
  EXPECT_EQ(ErrorOfString("<Node>\n<include href='.'/></Node>"),
            "scene.xml:2: error: '.' is not a regular file");
  EXPECT_EQ(ErrorOfFile("none.xml"), "error: scene file 'none.xml' not found");
}

TEST_F(SceneLoaderTest, ComponentsCannotHaveChildrenOrTwoLoops) {
  EXPECT_EQ(ErrorOfString("<Node><FailAt name='f'>\n<Recorder/></FailAt></Node>"),
            "scene.xml:1: error: <FailAt> is a component: it cannot contain elements");
  EXPECT_EQ(ErrorOfString("<Node><DefaultAnimationLoop/>\n<DefaultAnimationLoop/></Node>"),
            "scene.xml:2: error: two animation loops in the root node: DefaultAnimationLoop "
            "'/DefaultAnimationLoop' and DefaultAnimationLoop '/DefaultAnimationLoop1'");
  EXPECT_EQ(ErrorOfString("<Node><Node name='n'>\n<DefaultAnimationLoop/></Node></Node>"),
            "scene.xml:2: error: DefaultAnimationLoop '/n/DefaultAnimationLoop': an animation "
            "loop must be in the root node");
}

TEST_F(SceneLoaderTest, SetFieldThroughTheApi) {
  auto scene = Scene::LoadString("<Node><Everything name='e' needed='1'/></Node>");
  scene->SetField("e.count", "4");
  scene->Init();
  EXPECT_EQ(scene->Find<testing::Everything>("e")->count(), 4);
  try {
    scene->SetField("e.nope", "1");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "error: field path 'e.nope': Everything '/e' has no field 'nope'");
  }
  EXPECT_THROW(scene->SetField("missing.count", "1"), InputError);
  EXPECT_THROW(scene->SetField("e.count", "100"), InputError);
}

}  // namespace
}  // namespace pliant::core
