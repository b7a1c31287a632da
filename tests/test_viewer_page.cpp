// The viewer page's data (render/viewer_page.hpp), without a browser: base64, the marker replaced
// once by JSON that cannot end its script element, refusals of a template without the marker or
// with two, the template this build carries (or the reason it has none), and the sphere maps'
// glTF names. tests/test_viewer.cpp (label browser) opens the pages in Chromium.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "render.hpp"
#include "shapes.hpp"
#include "viewer_page.hpp"

namespace {

TEST(ViewerPage, Base64OfTheRfc4648Vectors) {
  EXPECT_EQ(sm::base64_encode(""), "");
  EXPECT_EQ(sm::base64_encode("f"), "Zg==");
  EXPECT_EQ(sm::base64_encode("fo"), "Zm8=");
  EXPECT_EQ(sm::base64_encode("foo"), "Zm9v");
  EXPECT_EQ(sm::base64_encode("foob"), "Zm9vYg==");
  EXPECT_EQ(sm::base64_encode("fooba"), "Zm9vYmE=");
  EXPECT_EQ(sm::base64_encode("foobar"), "Zm9vYmFy");
  EXPECT_EQ(sm::base64_encode(std::string("\0\xff\xfe", 3)), "AP/+");
}

// The JSON between the two halves of a fake template.
nlohmann::json data_of(const std::string& html) {
  const std::string head = "<script id=\"sm-data\" type=\"application/json\">", tail = "</script>";
  EXPECT_EQ(html.rfind(head, 0), 0u) << html;
  EXPECT_EQ(html.size() >= tail.size() && html.compare(html.size() - tail.size(), tail.size(), tail), 0) << html;
  return nlohmann::json::parse(html.substr(head.size(), html.size() - head.size() - tail.size()));
}

TEST(ViewerPage, TheMarkerBecomesTheDataAndNoTextEndsTheScript) {
  sm::ViewerPage page;
  page.title = "a</script><script>alert(1)</script> <!-- \xe2\x86\x92 b";
  page.morph_glb = std::string("glTF\0\x01", 6);
  page.sphere_a_glb = "sphere a";
  page.details = {{"A", "x</SCRIPT>.off"}};
  page.camera.view_direction = {1, 2, 3};
  const std::string html =
      sm::viewer_page_html("<script id=\"sm-data\" type=\"application/json\">@SM_VIEWER_DATA@</script>", page);
  // Only the template's own "</script>" remains, and no "<" at all inside the data.
  EXPECT_EQ(html.find("</"), html.size() - 9) << html;
  EXPECT_EQ(html.find('<', 1), html.size() - 9) << html;
  const nlohmann::json j = data_of(html);
  EXPECT_EQ(j["title"], page.title);
  EXPECT_EQ(j["morph"], sm::base64_encode(page.morph_glb));
  EXPECT_EQ(j["sphere_a"], sm::base64_encode("sphere a"));
  EXPECT_FALSE(j.contains("sphere_b"));  // an empty file is left out
  EXPECT_EQ(j["details"][0][1], "x</SCRIPT>.off");
  EXPECT_EQ(j["camera"]["view_direction"], nlohmann::json({1.0, 2.0, 3.0}));
  EXPECT_EQ(j["camera"]["field_of_view_deg"], sm::RenderOptions{}.field_of_view_deg);
  EXPECT_EQ(j["camera"]["margin"], sm::RenderOptions{}.margin);
}

TEST(ViewerPage, ATemplateWithoutTheMarkerOnceIsRefused) {
  const sm::ViewerPage page;
  EXPECT_THROW(sm::viewer_page_html("<html></html>", page), std::invalid_argument);
  EXPECT_THROW(sm::viewer_page_html("@SM_VIEWER_DATA@ @SM_VIEWER_DATA@", page), std::invalid_argument);
  EXPECT_NO_THROW(sm::viewer_page_html("@SM_VIEWER_DATA@", page));
}

TEST(ViewerPage, TheBuildHasATemplateOrSaysWhy) {
  const std::string_view t = sm::viewer_template();
  if (t.empty()) {
    EXPECT_NE(sm::viewer_template_missing().find("npm ci"), std::string_view::npos) << sm::viewer_template_missing();
    return;
  }
  EXPECT_TRUE(sm::viewer_template_missing().empty());
  const std::string s(t);
  ASSERT_NE(s.find("@SM_VIEWER_DATA@"), std::string::npos);
  EXPECT_EQ(s.find("@SM_VIEWER_DATA@"), s.rfind("@SM_VIEWER_DATA@"));
  // Self-contained: the bundled script is inline, and nothing names another file or a network address.
  EXPECT_EQ(s.find("<script src"), std::string::npos);
  EXPECT_EQ(s.find("<link"), std::string::npos);
  EXPECT_NE(s.find("three.js"), std::string::npos) << "three.js's licence notice is kept in the bundle";
  EXPECT_NO_THROW(sm::viewer_page_html(t, sm::ViewerPage{}));
}

TEST(ViewerPage, SphereMapGlbIsTheMeshOnItsMapWithTheMeshAsTarget) {
  const sm::TriMesh mesh = sm::shapes::bumpy_sphere(1, 0.3, 5);
  const sm::TriMesh sphere = sm::shapes::icosphere(1);  // same faces, unit vertices
  const std::string bytes = sm::morph_glb(sphere.F, sphere.V, mesh.V, "sphere_a", "A");
  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                          static_cast<unsigned>(bytes.size())))
      << err;
  ASSERT_EQ(m.meshes.size(), 1u);
  EXPECT_EQ(m.meshes[0].name, "sphere_a");
  EXPECT_EQ(m.nodes.at(0).name, "sphere_a");
  EXPECT_EQ(m.meshes[0].extras.Get("targetNames").Get(0).Get<std::string>(), "A");
  // The default name is the morph's, as morph.glb has always had it.
  tinygltf::Model d;
  const std::string def = sm::morph_glb(sphere.F, sphere.V, mesh.V);
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&d, &err, &warn, reinterpret_cast<const unsigned char*>(def.data()),
                                          static_cast<unsigned>(def.size())));
  EXPECT_EQ(d.meshes[0].name, "morph");
  EXPECT_EQ(d.meshes[0].extras.Get("targetNames").Get(0).Get<std::string>(), "B");
}

}  // namespace
