# Test-only knowledge base: a steam heater with outlet temperature control.
format_version: 1
name: heat-exchanger
title: Steam heater E1 with outlet temperature control
version: "0.1.0"
documents:
  - {id: notes, title: Steam heater operating notes, path: docs/exchanger-notes.md}
elements:
  - {id: E1, kind: heater}
  - {id: TV1, kind: valve, tags: [TV1.POS]}
  - {id: TC1, kind: controller, tags: [TC1.PV, TC1.SV, TC1.MV]}
  - {id: FI1, kind: sensor, tags: [FI1.PV]}
  - {id: FI2, kind: sensor, tags: [FI2.PV]}
  - {id: TI2, kind: sensor, tags: [TI2.PV]}
  - {id: FV1, kind: valve, tags: [FV1.MV]}
controllers:
  - {id: TC1, pv: TC1.PV, sv: TC1.SV, mv: TC1.MV}
quantities:
  - {id: steam_pressure}
  - {id: tv1_position}
  - {id: steam_flow}
  - {id: heat_duty}
  - {id: fouling}
  - {id: process_flow}
  - {id: inlet_temp}
  - {id: outlet_temp}
  - {id: tc1_setpoint}
  - {id: tc1_output}
  - {id: fv1_opening}
tags:
  - {tag: TC1.PV, quantity: outlet_temp, unit: degC, normal: 150.0, band: 0.5, span: [0, 250], protected: true}
  - {tag: TC1.SV, quantity: tc1_setpoint, unit: degC, normal: 150.0, band: 0.1, span: [0, 250]}
  - {tag: TC1.MV, quantity: tc1_output, unit: "%", normal: 50.0, band: 1.0, span: [0, 100]}
  - {tag: FI1.PV, quantity: process_flow, unit: t/h, normal: 30.0, band: 0.5, span: [0, 60], protected: true}
  - {tag: FI2.PV, quantity: steam_flow, unit: t/h, normal: 3.0, band: 0.1, span: [0, 6]}
  - {tag: TI2.PV, quantity: inlet_temp, unit: degC, normal: 80.0, band: 0.5, span: [0, 200]}
  - {tag: TV1.POS, quantity: tv1_position, unit: "%", normal: 50.0, band: 1.0, span: [0, 100], observability: field}
  - {tag: FV1.MV, quantity: fv1_opening, unit: "%", normal: 60.0, band: 0.5, span: [0, 100]}
manipulables:
  - {id: TC1.SV, kind: setpoint, tag: TC1.SV, controller: TC1, requires_mode: AUTO, range: [100, 200], max_step: 5, cost: 1}
  - {id: TC1.MV, kind: output, tag: TC1.MV, controller: TC1, requires_mode: MAN, range: [0, 100], max_step: 10, cost: 2,
     citations: [{document: notes, section: temperature, excerpt: "TC1.MV can be set by hand only in MAN."}]}
  - {id: TC1.MODE, kind: mode, controller: TC1, cost: 2}
  - {id: FV1.MV, kind: manual, tag: FV1.MV, range: [0, 100], max_step: 10, cost: 1}
rules:
  - {id: H01, text: IF the steam header pressure rises THEN the steam flow rises, if: {quantity: steam_pressure, direction: up}, then: {quantity: steam_flow, direction: up}, delay: immediate,
     citations: [{document: notes, section: temperature, excerpt: "The steam flow also follows the steam header pressure."}]}
  - {id: H02, text: IF TV1 opens THEN the steam flow rises, if: {quantity: tv1_position, direction: up}, then: {quantity: steam_flow, direction: up}, delay: immediate,
     citations: [{document: notes, section: temperature, excerpt: "The steam flow follows the opening of TV1."}]}
  - {id: H03, text: IF the TC1 output rises THEN TV1 opens, if: {quantity: tc1_output, direction: up}, then: {quantity: tv1_position, direction: up}, delay: immediate,
     citations: [{document: notes, section: temperature, excerpt: "TV1 follows the TC1 output."}]}
  - {id: H04, text: IF the steam flow rises THEN the heat duty rises, if: {quantity: steam_flow, direction: up}, then: {quantity: heat_duty, direction: up}, delay: fast,
     citations: [{document: notes, section: temperature, excerpt: "More steam flow gives more heat duty."}]}
  - {id: H05, text: IF fouling grows THEN the heat duty falls, if: {quantity: fouling, direction: up}, then: {quantity: heat_duty, direction: down}, delay: slow,
     citations: [{document: notes, section: process, excerpt: "Fouling of the tubes lowers the heat duty."}]}
  - {id: H06, text: IF the heat duty rises THEN the outlet temperature rises, if: {quantity: heat_duty, direction: up}, then: {quantity: outlet_temp, direction: up}, delay: fast,
     citations: [{document: notes, section: temperature, excerpt: "More heat duty raises the outlet temperature."}]}
  - {id: H07, text: IF the process flow rises THEN the outlet temperature falls, if: {quantity: process_flow, direction: up}, then: {quantity: outlet_temp, direction: down}, delay: fast,
     citations: [{document: notes, section: process, excerpt: "More process flow lowers the outlet temperature."}]}
  - {id: H08, text: IF the inlet temperature rises THEN the outlet temperature rises, if: {quantity: inlet_temp, direction: up}, then: {quantity: outlet_temp, direction: up}, delay: fast,
     citations: [{document: notes, section: process, excerpt: "A warmer inlet raises the outlet temperature."}]}
  - {id: H09, text: IF the outlet temperature rises THEN TC1 closes TV1, if: {quantity: outlet_temp, direction: up}, then: {quantity: tc1_output, direction: down}, when: [{controller: TC1, mode: AUTO}], delay: immediate,
     citations: [{document: notes, section: temperature, excerpt: "If the outlet temperature rises, TC1 closes TV1."}]}
  - {id: H10, text: IF TC1.SV is raised THEN TC1 opens TV1, if: {quantity: tc1_setpoint, direction: up}, then: {quantity: tc1_output, direction: up}, when: [{controller: TC1, mode: AUTO}], delay: immediate,
     citations: [{document: notes, section: temperature, excerpt: "Raising TC1.SV makes TC1 open TV1."}]}
  - {id: H11, text: IF FV1 opens THEN the process flow rises, if: {quantity: fv1_opening, direction: up}, then: {quantity: process_flow, direction: up}, delay: immediate,
     citations: [{document: notes, section: process, excerpt: "The hand valve FV1 sets the process flow."}]}
malfunctions:
  - {id: steam_pressure_drop, title: Steam header pressure drop, root: {quantity: steam_pressure, direction: down}, prior: 1,
     symptoms: [{tag: FI2.PV, direction: down}, {tag: TC1.PV, direction: down}, {tag: TC1.MV, direction: up}]}
  - {id: fouling, title: Tube fouling, root: {quantity: fouling, direction: up}, prior: 2,
     symptoms: [{tag: TC1.PV, direction: down}, {tag: TC1.MV, direction: up}, {tag: FI2.PV, direction: up}]}
  - {id: inlet_temp_change, title: Inlet temperature change, root: {quantity: inlet_temp, direction: down}, both_directions: true, prior: 1,
     symptoms: [{tag: TI2.PV, direction: down}, {tag: TC1.PV, direction: down}]}
  - {id: tv1_stuck, title: TV1 stuck, root: {quantity: tv1_position, direction: down}, both_directions: true, prior: 3, disables: [H03],
     symptoms: [{tag: FI2.PV, direction: down}, {tag: TC1.PV, direction: down}, {tag: TC1.MV, direction: up}]}
