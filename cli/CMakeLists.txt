# The thin command-line program: argument parsing, messages and exit codes over pipeline/.
add_executable(spheremorph main.cpp)
target_link_libraries(spheremorph PRIVATE sm_morph CLI11::CLI11)
