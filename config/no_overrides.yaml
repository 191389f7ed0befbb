# The launch file's default params_file: no parameter overrides (a ros__parameters file is
# always passed, so the argument needs no conditional nodes).
/**:
  ros__parameters: {}
