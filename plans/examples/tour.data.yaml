# The tours of tour.yaml: instance name -> parameter values.
death:
  exhibits: [1, 2, 3, 4, 5, 6]
tools:
  exhibits: [1, 2, 3, 4, 5]
religion:
  exhibits: [1, 2, 3, 4, 5]
art:
  exhibits: [1, 2, 3, 4, 5]
