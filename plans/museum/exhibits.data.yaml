# The exhibit map of the simulated museum study (paper: section III, "The Museum Scenario").
#
# An archaeological gallery about 32 m x 14 m (x runs from the entrance, west, to the far
# east wall; y from the south wall to the north wall), laid out chronologically: stone age
# near the entrance, early modern at the far end. Four guided tours; the exhibits, their
# names, positions and texts are illustrative, not the museum's real catalogue.
#
# Read by pnpy.museum.exhibits.load_exhibits. Per tour: the introduction length
# (describeTour) and its exhibits in the static tour order (id: the k of gotoExhibit_k, distinct),
# each with its position and the word counts of its description (describeExhibit) and of the
# extra description (describeMoreExhibit). Speech lasts words / speech_rate seconds; a walk
# lasts path_factor * straight-line distance / robot_speed seconds.
#
# `appeal` (0..1, default 0.5) is how much visitors tend to like an exhibit. Only the
# simulated visitors use it (pnpy.museum.visitor.DefaultVisitorModel); the robot never sees it.
# The static order zigzags across the gallery, so shorter or more appealing orders exist.

units: {distance: m, speed: m/s, speech_rate: words/s, time: s}

robot_speed: 0.4        # m/s, the guiding speed of the robot
speech_rate: 2.3        # words/s of the text-to-speech voice
path_factor: 1.25       # walked path / straight-line distance (showcases, visitors in the way)
wait_seconds: 5.0       # doNothing: a short wait
goodbye_words: 18       # endTour: "That was the end of our tour, thank you for ..."
start: [2.0, 7.0]       # where every tour begins: the robot's spot by the gallery entrance

tours:
  death:
    title: Death and burial
    intro_words: 105
    exhibits:
      - {id: 1, name: Bronze Age collared urn,           position: [5.0, 11.5],  words: 150, more_words: 120, appeal: 0.45}
      - {id: 2, name: Roman cavalry officer's tombstone, position: [12.0, 2.0],  words: 170, more_words: 140, appeal: 0.75}
      - {id: 3, name: Roman lead coffin,                 position: [26.0, 11.0], words: 140, more_words: 130, appeal: 0.60}
      - {id: 4, name: Anglo-Saxon cremation urns,        position: [9.0, 10.5],  words: 130, more_words: 110, appeal: 0.35}
      - {id: 5, name: Viking-age warrior burial,         position: [20.0, 3.0],  words: 160, more_words: 150, appeal: 0.80}
      - {id: 6, name: Medieval grave slab,               position: [29.0, 6.0],  words: 120, more_words: 100, appeal: 0.40}
  tools:
    title: Tools and technology
    intro_words: 90
    exhibits:
      - {id: 1, name: Palaeolithic hand axe,             position: [3.5, 2.5],   words: 130, more_words: 110, appeal: 0.50}
      - {id: 2, name: Mesolithic flint microliths,       position: [15.0, 12.5], words: 120, more_words: 100, appeal: 0.30}
      - {id: 3, name: Bronze Age axe mould,              position: [7.0, 6.5],   words: 150, more_words: 120, appeal: 0.65}
      - {id: 4, name: Roman carpenter's tools,           position: [22.0, 2.0],  words: 140, more_words: 130, appeal: 0.55}
      - {id: 5, name: Medieval loom weights,             position: [17.0, 9.0],  words: 110, more_words: 100, appeal: 0.35}
  religion:
    title: Gods and beliefs
    intro_words: 95
    exhibits:
      - {id: 1, name: Iron Age votive offerings from the river, position: [8.0, 2.0], words: 160, more_words: 140, appeal: 0.70}
      - {id: 2, name: Roman altar to the Mother Goddesses, position: [24.0, 12.0], words: 150, more_words: 120, appeal: 0.50}
      - {id: 3, name: Roman figurine of Mercury,         position: [11.0, 12.5], words: 120, more_words: 100, appeal: 0.45}
      - {id: 4, name: Anglo-Saxon cross fragment,        position: [27.0, 3.0],  words: 140, more_words: 120, appeal: 0.40}
      - {id: 5, name: Medieval pilgrim badges,           position: [18.0, 6.5],  words: 130, more_words: 110, appeal: 0.60}
  art:
    title: Art and craft
    intro_words: 100
    exhibits:
      - {id: 1, name: Bronze Age gold lunula,            position: [4.0, 9.0],   words: 130, more_words: 110, appeal: 0.60}
      - {id: 2, name: Roman mosaic panel,                position: [21.0, 11.5], words: 170, more_words: 150, appeal: 0.80}
      - {id: 3, name: Roman painted wall plaster,        position: [6.5, 3.0],   words: 120, more_words: 100, appeal: 0.35}
      - {id: 4, name: Anglo-Saxon brooches,              position: [25.0, 4.5],  words: 140, more_words: 120, appeal: 0.55}
      - {id: 5, name: Medieval stained glass,            position: [13.5, 8.0],  words: 120, more_words: 110, appeal: 0.45}
