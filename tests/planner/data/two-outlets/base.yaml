# Test-only knowledge base (format 2): a surge tank with a controlled outlet (LC1 -> LV1) and a
# hand-operated bypass outlet (HV2) to a sump that must not overfill.
format_version: 2
name: two-outlets
title: Surge tank TK2 with two outlet valves
version: "0.1.0"
planner: {max_path_length: 10, max_steps: 4, max_causes: 2, timeout_s: 10}
documents:
  - {id: notes, title: Surge tank operating notes, path: docs/outlet-notes.md}
elements:
  - {id: FEED, kind: feed}
  - {id: TK2, kind: vessel, tags: [LC1.PV]}
  - {id: LC1, kind: controller, tags: [LC1.SV, LC1.MV]}
  - {id: LV1, kind: valve}
  - {id: HV2, kind: valve, tags: [HV2.POS]}
  - {id: SUMP, kind: vessel, tags: [LI3.PV]}
controllers:
  - {id: LC1, pv: LC1.PV, sv: LC1.SV, mv: LC1.MV, action: direct}
quantities:
  - {id: feed_surge}
  - {id: inflow}
  - {id: level, element: TK2}
  - {id: lc1_setpoint}
  - {id: lc1_output}
  - {id: lv1_position, element: LV1}
  - {id: outflow1}
  - {id: hv2_position, element: HV2}
  - {id: outflow2}
  - {id: sump_level, element: SUMP}
tags:
  - {tag: FI1.PV, quantity: inflow, unit: m3/h, normal: 20.0, band: 0.5, span: [0, 40]}
  - {tag: LC1.PV, quantity: level, unit: "%", normal: 50.0, band: 1.0, span: [0, 100], protected: true}
  - {tag: LC1.SV, quantity: lc1_setpoint, unit: "%", normal: 50.0, band: 0.5, span: [0, 100]}
  - {tag: LC1.MV, quantity: lc1_output, unit: "%", normal: 60.0, band: 1.0, span: [0, 100]}
  - {tag: FI2.PV, quantity: outflow1, unit: m3/h, normal: 20.0, band: 0.5, span: [0, 40]}
  - {tag: HV2.POS, quantity: hv2_position, unit: "%", normal: 0.0, band: 1.0, span: [0, 100], observability: field}
  - {tag: FI3.PV, quantity: outflow2, unit: m3/h, normal: 0.0, band: 0.5, span: [0, 40]}
  - {tag: LI3.PV, quantity: sump_level, unit: "%", normal: 20.0, band: 1.0, span: [0, 100]}
manipulables:
  - {id: LC1.SV, kind: setpoint, tag: LC1.SV, controller: LC1, requires_mode: AUTO, range: [10, 90], max_step: 5, cost: 1}
  - {id: LC1.MV, kind: output, tag: LC1.MV, controller: LC1, requires_mode: MAN, range: [0, 100], max_step: 10, cost: 2,
     citations: [{document: notes, section: level, excerpt: "LC1.MV can be set by hand only in MAN."}]}
  - {id: LC1.MODE, kind: mode, controller: LC1, cost: 2}
  - {id: HV2.POS, kind: manual, tag: HV2.POS, range: [0, 100], max_step: 10, cost: 2,
     citations: [{document: notes, section: bypass, excerpt: "HV2 is a hand valve on the bypass outlet to the sump."}]}
actuators:
  - {element: LV1, quantity: lv1_position, tag: LC1.MV, controller: LC1,
     citations: [{document: notes, section: lv1, excerpt: "at 100 % it cannot open any further."}]}
  - {element: HV2, quantity: hv2_position, tag: HV2.POS}
constraints:
  - {tag: LI3.PV, must_not: up, citations: [{document: notes, section: bypass, excerpt: "The sump must not overfill."}]}
rules:
  - {id: K01, text: IF the feed surges THEN the inlet flow rises, if: {quantity: feed_surge, direction: up}, then: {quantity: inflow, direction: up}, delay: immediate,
     citations: [{document: notes, section: feed, excerpt: "A surge of the upstream feed raises the inlet flow at once."}]}
  - {id: K02, text: IF the inlet flow rises THEN the level rises, if: {quantity: inflow, direction: up}, then: {quantity: level, direction: up}, delay: fast,
     citations: [{document: notes, section: level, excerpt: "More inlet flow fills the tank."}]}
  - {id: K03, text: IF the outflow through LV1 rises THEN the level falls, if: {quantity: outflow1, direction: up}, then: {quantity: level, direction: down}, delay: fast,
     citations: [{document: notes, section: level, excerpt: "More outflow through either outlet drains the tank."}]}
  - {id: K04, text: IF the outflow through HV2 rises THEN the level falls, if: {quantity: outflow2, direction: up}, then: {quantity: level, direction: down}, delay: fast,
     citations: [{document: notes, section: level, excerpt: "More outflow through either outlet drains the tank."}]}
  - {id: K05, text: IF the level rises THEN LC1 opens LV1, if: {quantity: level, direction: up}, then: {quantity: lc1_output, direction: up}, when: [{controller: LC1, mode: AUTO}], delay: immediate,
     citations: [{document: notes, section: level, excerpt: "LC1 is direct acting: if the level of TK2 rises, LC1 opens LV1."}]}
  - {id: K06, text: IF LC1.SV is raised THEN LC1 closes LV1, if: {quantity: lc1_setpoint, direction: up}, then: {quantity: lc1_output, direction: down}, when: [{controller: LC1, mode: AUTO}], delay: immediate,
     citations: [{document: notes, section: level, excerpt: "Raising LC1.SV makes LC1 close LV1."}]}
  - {id: K07, text: IF the LC1 output rises THEN LV1 opens, if: {quantity: lc1_output, direction: up}, then: {quantity: lv1_position, direction: up}, delay: immediate,
     citations: [{document: notes, section: level, excerpt: "LV1 follows the LC1 output."}]}
  - {id: K08, text: IF LV1 opens THEN the outflow through LV1 rises, if: {quantity: lv1_position, direction: up}, then: {quantity: outflow1, direction: up}, delay: immediate,
     citations: [{document: notes, section: level, excerpt: "The outflow through LV1 follows its opening."}]}
  - {id: K09, text: IF HV2 opens THEN the outflow through HV2 rises, if: {quantity: hv2_position, direction: up}, then: {quantity: outflow2, direction: up}, delay: immediate,
     citations: [{document: notes, section: bypass, excerpt: "The outflow through HV2 follows its opening."}]}
  - {id: K10, text: IF the outflow through HV2 rises THEN the sump level rises, if: {quantity: outflow2, direction: up}, then: {quantity: sump_level, direction: up}, delay: fast,
     citations: [{document: notes, section: bypass, excerpt: "The bypass outlet drains into the sump."}]}
malfunctions:
  - {id: feed_surge, title: Feed surge, root: {quantity: feed_surge, direction: up}, both_directions: true, prior: 1,
     symptoms: [{tag: FI1.PV, direction: up}, {tag: LC1.PV, direction: up}]}
