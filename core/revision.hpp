#pragma once
// The source revision the binary was built from (generated at build time by cmake/revision.cmake):
// a commit id, with "-dirty" when tracked files had uncommitted changes, or "unknown".
namespace sm {
const char* git_revision();
}  // namespace sm
