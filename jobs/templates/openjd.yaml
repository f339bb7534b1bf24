# Open Job Description (the format AWS Deadline Cloud runs): one task per Prosody job line.
# Submit with LastLine = $(prosody plan job.json | wc -l) - 1 (ranges are inclusive); run locally
# with `openjd run`.
specificationVersion: jobtemplate-2023-09
name: Prosody bake
parameterDefinitions:
  - name: JobFile
    type: PATH
    objectType: FILE
    dataFlow: IN
  - name: LastLine
    type: INT
    minValue: 0
steps:
  - name: Bake
    parameterSpace:
      taskParameterDefinitions:
        - name: Line
          type: INT
          range: "0-{{Param.LastLine}}"
    script:
      actions:
        onRun:
          command: prosody
          args: ["bake", "{{Param.JobFile}}", "--task-index", "{{Task.Param.Line}}", "--machine-readable"]
          cancelation:
            mode: NOTIFY_THEN_TERMINATE
