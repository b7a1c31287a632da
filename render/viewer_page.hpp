#pragma once
// The interactive viewer page of a morph (viewer/): one self-contained HTML file, three.js and the
// glTF files inlined, which opens offline by double-click. Its template (viewer/src, bundled by
// viewer/build.mjs) is compiled into this build when the build had Node.js and viewer/node_modules
// (viewer/embed_template.cmake); viewer_template() is empty otherwise, and viewer_template_missing()
// says why and what to run.
//
// The template holds the marker @SM_VIEWER_DATA@ exactly once, inside
// <script type="application/json" id="sm-data">; viewer_page_html() replaces it with
//   {"title", "morph", "sphere_a", "sphere_b" (the .glb files in base64; the spheres may be absent),
//    "camera": {view_direction, up, field_of_view_deg, margin}, "details": [[key, value], ...]}
// with every '<' written "\u003c", so no text can end the script element early.
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "render.hpp"

namespace sm {

struct ViewerPage {
  std::string title;                                         ///< shown in the page's header and tab
  std::string morph_glb;                                     ///< bytes of morph.glb (write_morph_glb's file)
  std::string sphere_a_glb, sphere_b_glb;                    ///< bytes of the sphere maps' glTF; empty: none shown
  std::vector<std::pair<std::string, std::string>> details;  ///< key / value lines shown beside the views
  RenderOptions camera;  ///< view_direction, up, field_of_view_deg and margin frame the page as the frames
};

/// The page template compiled into this build; empty when the build had none.
std::string_view viewer_template();

/// Why this build has no template and what to run to get one (e.g. "viewer/node_modules is missing
/// (run `npm ci` in viewer/ ...)"); empty when it has one.
std::string_view viewer_template_missing();

/// RFC 4648 base64 with padding.
std::string base64_encode(std::string_view bytes);

/// The page: tmpl with its data marker replaced by page's JSON (see the file comment). Throws
/// std::invalid_argument when tmpl does not hold the marker exactly once.
std::string viewer_page_html(std::string_view tmpl, const ViewerPage& page);

}  // namespace sm
