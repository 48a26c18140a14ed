add_subdirectory(serve)
add_subdirectory(cli)
add_subdirectory(bench)
