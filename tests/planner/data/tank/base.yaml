# Test-only knowledge base: a buffer tank with inlet flow control and level control.
format_version: 1
name: tank
title: Buffer tank TK1 with inlet flow and level control
version: "0.1.0"
planner: {max_path_length: 10, max_steps: 4, max_causes: 2, timeout_s: 10}
documents:
  - {id: notes, title: Buffer tank operating notes, path: docs/tank-notes.md}
elements:
  - {id: FEED, kind: feed}
  - {id: FV1, kind: valve}
  - {id: FI1, kind: sensor, tags: [FI1.PV]}
  - {id: FC1, kind: controller, tags: [FC1.SV, FC1.MV]}
  - {id: TK1, kind: vessel, tags: [LC1.PV]}
  - {id: LC1, kind: controller, tags: [LC1.SV, LC1.MV]}
  - {id: LV1, kind: valve}
  - {id: FI2, kind: sensor, tags: [FI2.PV]}
controllers:
  - {id: FC1, pv: FI1.PV, sv: FC1.SV, mv: FC1.MV, action: reverse}
  - {id: LC1, pv: LC1.PV, sv: LC1.SV, mv: LC1.MV, action: direct}
quantities:
  - {id: supply_pressure}
  - {id: fv1_position}
  - {id: inflow}
  - {id: fc1_setpoint}
  - {id: fc1_output}
  - {id: level}
  - {id: lc1_setpoint}
  - {id: lc1_output}
  - {id: lv1_position}
  - {id: outflow}
  - {id: outlet_resistance}
tags:
  - {tag: FI1.PV, quantity: inflow, unit: m3/h, normal: 20.0, band: 0.5, span: [0, 40], protected: true}
  - {tag: FC1.SV, quantity: fc1_setpoint, unit: m3/h, normal: 20.0, band: 0.1, span: [0, 40]}
  - {tag: FC1.MV, quantity: fc1_output, unit: "%", normal: 50.0, band: 1.0, span: [0, 100]}
  - {tag: LC1.PV, quantity: level, unit: "%", normal: 50.0, band: 1.0, span: [0, 100], protected: true}
  - {tag: LC1.SV, quantity: lc1_setpoint, unit: "%", normal: 50.0, band: 0.5, span: [0, 100]}
  - {tag: LC1.MV, quantity: lc1_output, unit: "%", normal: 50.0, band: 1.0, span: [0, 100]}
  - {tag: FI2.PV, quantity: outflow, unit: m3/h, normal: 20.0, band: 0.5, span: [0, 40]}
manipulables:
  - {id: FC1.SV, kind: setpoint, tag: FC1.SV, controller: FC1, requires_mode: AUTO, range: [0, 40], max_step: 2, cost: 1}
  - {id: FC1.MV, kind: output, tag: FC1.MV, controller: FC1, requires_mode: MAN, range: [0, 100], max_step: 10, cost: 2,
     citations: [{document: notes, section: inlet, excerpt: "FC1.MV can be set by hand only in MAN."}]}
  - {id: FC1.MODE, kind: mode, controller: FC1, cost: 2}
  - {id: LC1.SV, kind: setpoint, tag: LC1.SV, controller: LC1, requires_mode: AUTO, range: [10, 90], max_step: 5, cost: 1}
  - {id: LC1.MV, kind: output, tag: LC1.MV, controller: LC1, requires_mode: MAN, range: [0, 100], max_step: 10, cost: 2,
     citations: [{document: notes, section: level, excerpt: "LC1.MV can be set by hand only in MAN."}]}
  - {id: LC1.MODE, kind: mode, controller: LC1, cost: 2}
rules:
  - {id: T01, text: IF the supply pressure rises THEN the inlet flow rises, if: {quantity: supply_pressure, direction: up}, then: {quantity: inflow, direction: up}, delay: immediate,
     citations: [{document: notes, section: inlet, excerpt: "A higher supply pressure pushes more liquid through FV1."}]}
  - {id: T02, text: IF FV1 opens THEN the inlet flow rises, if: {quantity: fv1_position, direction: up}, then: {quantity: inflow, direction: up}, delay: immediate,
     citations: [{document: notes, section: inlet, excerpt: "The inlet flow follows the opening of FV1."}]}
  - {id: T03, text: IF the FC1 output rises THEN FV1 opens, if: {quantity: fc1_output, direction: up}, then: {quantity: fv1_position, direction: up}, delay: immediate,
     citations: [{document: notes, section: inlet, excerpt: "FV1 follows the FC1 output."}]}
  - {id: T04, text: IF the inlet flow rises THEN FC1 closes FV1, if: {quantity: inflow, direction: up}, then: {quantity: fc1_output, direction: down}, when: [{controller: FC1, mode: AUTO}], delay: immediate,
     citations: [{document: notes, section: inlet, excerpt: "If the inlet flow rises, FC1 closes FV1."}]}
  - {id: T05, text: IF FC1.SV is raised THEN FC1 opens FV1, if: {quantity: fc1_setpoint, direction: up}, then: {quantity: fc1_output, direction: up}, when: [{controller: FC1, mode: AUTO}], delay: immediate,
     citations: [{document: notes, section: inlet, excerpt: "Raising FC1.SV makes FC1 open FV1."}]}
  - {id: T06, text: IF the inlet flow rises THEN the level rises, if: {quantity: inflow, direction: up}, then: {quantity: level, direction: up}, delay: fast,
     citations: [{document: notes, section: level, excerpt: "More inlet flow fills the tank."}]}
  - {id: T07, text: IF the outflow rises THEN the level falls, if: {quantity: outflow, direction: up}, then: {quantity: level, direction: down}, delay: fast,
     citations: [{document: notes, section: level, excerpt: "More outflow drains the tank."}]}
  - {id: T08, text: IF the level rises THEN LC1 opens LV1, if: {quantity: level, direction: up}, then: {quantity: lc1_output, direction: up}, when: [{controller: LC1, mode: AUTO}], delay: immediate,
     citations: [{document: notes, section: level, excerpt: "LC1 is direct acting: if the level rises, LC1 opens LV1."}]}
  - {id: T09, text: IF LC1.SV is raised THEN LC1 closes LV1, if: {quantity: lc1_setpoint, direction: up}, then: {quantity: lc1_output, direction: down}, when: [{controller: LC1, mode: AUTO}], delay: immediate,
     citations: [{document: notes, section: level, excerpt: "Raising LC1.SV makes LC1 close LV1."}]}
  - {id: T10, text: IF the LC1 output rises THEN LV1 opens, if: {quantity: lc1_output, direction: up}, then: {quantity: lv1_position, direction: up}, delay: immediate,
     citations: [{document: notes, section: level, excerpt: "LV1 follows the LC1 output."}]}
  - {id: T11, text: IF LV1 opens THEN the outflow rises, if: {quantity: lv1_position, direction: up}, then: {quantity: outflow, direction: up}, delay: immediate,
     citations: [{document: notes, section: level, excerpt: "The outflow follows the opening of LV1."}]}
  - {id: T12, text: IF the outlet resistance rises THEN the outflow falls, if: {quantity: outlet_resistance, direction: up}, then: {quantity: outflow, direction: down}, delay: immediate,
     citations: [{document: notes, section: level, excerpt: "A blocked outlet line passes less liquid."}]}
  - {id: T13, text: IF the level rises THEN the outflow rises, if: {quantity: level, direction: up}, then: {quantity: outflow, direction: up}, delay: fast,
     citations: [{document: notes, section: level, excerpt: "A higher level pushes more liquid out through the outlet."}]}
malfunctions:
  - {id: supply_change, title: Supply pressure change, root: {quantity: supply_pressure, direction: up}, both_directions: true, prior: 1,
     symptoms: [{tag: FI1.PV, direction: up}, {tag: FC1.MV, direction: down}]}
  - {id: outlet_blockage, title: Outlet line blockage, root: {quantity: outlet_resistance, direction: up}, prior: 2,
     symptoms: [{tag: FI2.PV, direction: down}, {tag: LC1.PV, direction: up}, {tag: LC1.MV, direction: up}]}
  - {id: lv1_stuck, title: LV1 stuck, root: {quantity: lv1_position, direction: down}, both_directions: true, prior: 3, disables: [T10],
     symptoms: [{tag: FI2.PV, direction: down}, {tag: LC1.PV, direction: up}, {tag: LC1.MV, direction: up}]}
