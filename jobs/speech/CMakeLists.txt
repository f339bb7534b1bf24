# What a line says: a transcript aligned to the audio (PocketSphinx phones, the judgment of the fit)
# and the one decision between its phones and the audio's own cues for the lip sync.
add_library(prosody_speech STATIC phoneme_align.cpp lipsync_source.cpp)
target_link_libraries(prosody_speech PUBLIC prosody_base prosody_animation PRIVATE prosody_media prosody_sphinx prosody_warnings)
# The acoustic model and dictionary of Debian's pocketsphinx-en-us, where pkg-config says they are.
set_source_files_properties(phoneme_align.cpp PROPERTIES COMPILE_DEFINITIONS "PROSODY_SPHINX_MODELDIR=\"${SPHINX_MODELDIR}\"")
