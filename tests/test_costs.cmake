# Read by ctest after the discovered tests' own files (tests/CMakeLists.txt): the longest tests'
# seconds under AddressSanitizer (ASan build, 2 cores), as COST, so a run without timing history
# (every CI run is a fresh clone) starts them first. Started in test order, the 260 s option sweep
# began last and ran alone for two minutes at the end of the sanitizer suite. ctest ignores a name
# that no longer exists, so a renamed test only loses its place in the queue.
foreach(entry
    "Codes.EveryOptionOfEverySubcommandSweep=262"
    "Cli.EveryImagePathSurvivesEverySize=113"
    "Output.AFullDiskLeavesNothingBehind=97"
    "Track.TheRenderIsInSyncWithFiveOfTheSixGridActors=85"
    "Track.FootageWithoutAFaceIsMarkedNotInvented=47"
    "Job.EverySharedCharacterWritesEveryOutputKind=47"
    "Track.AProfileIsMarkedFacelessAndAThreeQuarterViewIsTracked=45"
    "Cli.ReviewHandlesOtherLengthsMissingAudioAndBadReferences=41"
    "Cli.AFullDiskOrAReadOnlyFolderIsAnIoErrorAndLeavesNothing=40"
    "Cli.BenchTablesEveryCharacterAtEverySize=36"
    "Cli.EveryHumanoidCharacterPerformsALine=36")
  string(REPLACE "=" ";" pair "${entry}")
  list(GET pair 0 name)
  list(GET pair 1 cost)
  set_tests_properties("${name}" PROPERTIES COST ${cost})
endforeach()
