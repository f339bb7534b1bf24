# Everything that touches files, media libraries and the command line, in wings that only look down:
#   cli -> runner -> review -> characters, speech, media -> base
# (README.md, "How it is built"; tests/check_layering.cmake keeps the arrows pointing down).
# jobs/ itself holds what users' job files are checked against: job.schema.json, examples/, templates/.
add_subdirectory(base)
add_subdirectory(media)
add_subdirectory(speech)
add_subdirectory(characters)
add_subdirectory(review)
add_subdirectory(runner)
add_subdirectory(cli)

# Every wing at once, for the tests and fuzz targets.
add_library(prosody_jobs INTERFACE)
target_link_libraries(prosody_jobs INTERFACE prosody_cli)
