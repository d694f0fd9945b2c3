color f()
{
    return texture("wood.png, S, T);
}
