# write_if_changed(PATH CONTENT): writes CONTENT to PATH only when the file's text differs, so
# that a generated source that did not change does not trigger recompilation. For -P scripts.
function(write_if_changed path content)
  set(current "")
  if(EXISTS "${path}")
    file(READ "${path}" current)
  endif()
  if(NOT current STREQUAL content)
    file(WRITE "${path}" "${content}")
  endif()
endfunction()
