/* inventory_cmd.h — the `railimpact inventory` subcommand (inventory_cmd.c). */
#ifndef RI_CLI_INVENTORY_CMD_H
#define RI_CLI_INVENTORY_CMD_H

/* argv: the arguments after "inventory". Returns the process exit status. */
int ri_cli_inventory(int argc, char **argv);

#endif
