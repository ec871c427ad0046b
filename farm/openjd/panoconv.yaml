# Open Job Description template: convert an equirect frame sequence into Gear VR
# cube strips with panoconv, frames in chunks (one task = one panoconv process
# converting a chunk of frames, several at once).
#
#   openjd check farm/openjd/panoconv.yaml
#   openjd run farm/openjd/panoconv.yaml \
#       -p InputPattern=/renders/shot_TB.####.exr -p OutputPattern=/out/shot.####.jpg \
#       -p Frames=1001-1100 -p ChunkSize=10
#
# Each task runs `panoconv equi2cube IN OUT --frames <chunk>` where <chunk> is the
# chunk's frame list as OpenJD writes it ("1001-1010", or "1-3,5,7-20:2" with
# NONCONTIGUOUS chunks; panoconv reads ':' as a step). Progress is reported with
# openjd_progress/openjd_status lines; a failing frame fails the task (exit 1)
# after the chunk's other frames are done (--skip-bad-frames). Outputs are
# written atomically, so a retried or cancelled task leaves no partial file.
# See docs/farm.md.
specificationVersion: 'jobtemplate-2023-09'
extensions:
  - TASK_CHUNKING
name: panoconv equi2cube {{RawParam.InputPattern}}
parameterDefinitions:
  - name: InputPattern
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: >-
      Equirect frames: a pattern such as shot_TB.####.exr, shot.%04d.exr,
      shot.$F4.exr, or per-eye files render_%V.####.exr.
  - name: OutputPattern
    type: PATH
    objectType: FILE
    dataFlow: OUT
    description: Cube strips, e.g. shot_gearvr.####.jpg (padding may differ from the input's).
  - name: Frames
    type: STRING
    default: "1-100"
    description: Frames to convert, an OpenJD range (1001-1100, 1001-1100:2, 1-3,5,7-20:2).
  - name: ChunkSize
    type: INT
    default: 10
    minValue: 1
    maxValue: 1000
    description: Frames per task (one panoconv process per chunk).
  - name: Jobs
    type: INT
    default: 0
    minValue: 0
    description: Frames converted at once in a task; 0 = the cores the task may use.
  - name: FaceSize
    type: INT
    default: 1536
    minValue: 1
    description: Cube face edge in pixels (Gear VR 360 Photos wants 1536).
  - name: Layout
    type: STRING
    default: strip
    allowedValues: [strip, hstrip, faces]
  - name: Convention
    type: STRING
    default: gearvr
    allowedValues: [gearvr, lefthanded, kartavr]
  - name: Interp
    type: STRING
    default: bilinear
    allowedValues: [nearest, bilinear, bicubic, lanczos]
  - name: Quality
    type: INT
    default: 95
    minValue: 1
    maxValue: 100
    description: JPEG quality (4:4:4 chroma).
  - name: Panoconv
    type: STRING
    default: panoconv
    description: The panoconv executable (a name on PATH or a full path).
steps:
  - name: Convert
    parameterSpace:
      taskParameterDefinitions:
        - name: Frame
          type: CHUNK[INT]
          range: "{{Param.Frames}}"
          chunks:
            defaultTaskCount: "{{Param.ChunkSize}}"
            rangeConstraint: NONCONTIGUOUS
    script:
      actions:
        onRun:
          command: "{{Param.Panoconv}}"
          args:
            - equi2cube
            - "{{Param.InputPattern}}"
            - "{{Param.OutputPattern}}"
            - --frames
            - "{{Task.Param.Frame}}"
            - --face-size
            - "{{Param.FaceSize}}"
            - --layout
            - "{{Param.Layout}}"
            - --convention
            - "{{Param.Convention}}"
            - --interp
            - "{{Param.Interp}}"
            - --quality
            - "{{Param.Quality}}"
            - --jobs
            - "{{Param.Jobs}}"
            - --skip-bad-frames
            - --progress
            - openjd
          cancelation:
            mode: NOTIFY_THEN_TERMINATE
            notifyPeriodInSeconds: 30
